//! One module per subcommand, each with `Args` (clap) and `run(Args) -> Result<(), Failure>`.

pub mod check;
pub mod equations;
pub mod linear;
pub mod critical;
pub mod eig;
pub mod r#gen;
pub mod locus;
pub mod lyapunov;
pub mod sensitivity;
pub mod simulate;
pub mod subsystems;
