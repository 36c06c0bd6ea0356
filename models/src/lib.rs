//! The bundled models in `models/*.rail`, compiled to Rust by this crate's build.rs.
