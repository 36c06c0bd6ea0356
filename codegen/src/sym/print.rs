//! Readable text and LaTeX printing (in progress).

pub fn latex_symbol(name: &str) -> String {
    name.to_string()
}
