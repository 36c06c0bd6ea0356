fn main() {
    rail_codegen::compile_models(&["../../models/wheelset_suspended.rail"]).unwrap();
}
