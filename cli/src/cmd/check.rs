//! `rail check FILE...`

use crate::common::Failure;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model files.
    #[arg(required = true)]
    pub files: Vec<std::path::PathBuf>,
    /// Print the validated IR as JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), Failure> {
    Err(Failure::BadInput(format!("rail check: not implemented yet ({} files)", args.files.len())))
}
