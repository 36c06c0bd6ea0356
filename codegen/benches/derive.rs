//! Derivation + linearisation of every bundled model (`cargo bench -p rail-codegen --bench
//! derive`). Target: the 17-DOF passenger car well under a second in release; numbers go to
//! BENCHMARKS.md beside the SymPy baseline of bench/compare/.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use rail_codegen::mechanics::{self, DeriveOptions};

fn models() -> Vec<(String, rail_dsl::ir::Model)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("models/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "rail"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .filter_map(|p| {
            let name = p.file_stem()?.to_string_lossy().into_owned();
            rail_dsl::load(&p).ok().map(|l| (name, l.model))
        })
        .collect()
}

fn derive(c: &mut Criterion) {
    let mut group = c.benchmark_group("derive_and_linearise");
    group.sample_size(10);
    for (name, model) in models() {
        group.bench_function(&name, |b| {
            b.iter(|| {
                let eom = mechanics::derive(&model, &DeriveOptions::default()).expect("derives");
                std::hint::black_box(eom.linear.c.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, derive);
criterion_main!(benches);
