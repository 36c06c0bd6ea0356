//! One module per subcommand, each with `Args` (clap) and `run(Args) -> Result<(), Failure>`.

pub mod check;
pub mod linear;
