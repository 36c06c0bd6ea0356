//! One module per subcommand, each with `Args` (clap) and `run(Args) -> Result<(), Failure>`.

pub mod bifurcation;
pub mod chebyshev;
pub mod check;
pub mod critical;
pub mod eig;
pub mod equations;
pub mod floquet;
pub mod r#gen;
pub mod limit_cycle;
pub mod linear;
pub mod locus;
pub mod lyapunov;
pub mod optimize;
pub mod reduce;
pub mod sensitivity;
pub mod simulate;
pub mod subsystems;
