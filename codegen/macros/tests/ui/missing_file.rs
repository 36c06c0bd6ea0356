// The model file does not exist: the error is at the literal and says the path is relative to
// CARGO_MANIFEST_DIR.
mod wheelset {
    rail_macros::rail_model!("tests/ui/models/no_such_model.rail");
}

fn main() {}
