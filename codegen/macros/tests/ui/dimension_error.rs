// Line 9 of the model adds a mass to a length: the rendered diagnostic must name that line.
mod broken {
    rail_macros::rail_model!("tests/ui/models/dimension_error.rail");
}

fn main() {}
