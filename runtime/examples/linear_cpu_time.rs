//! CPU time of the linear analyses on the benchmark's 36th-order chain of wheelsets, for a
//! machine too loaded for criterion's wall-clock numbers to mean much: process CPU time
//! (user + system, all threads, from /proc/self/stat) next to wall time.
//!
//! `cargo run --release -p rail-runtime --example linear_cpu_time`

use std::time::Instant;

use rail_runtime::LinearExt;
use rail_runtime::eigen::{Vectors, eig, first_order};
use rail_runtime::locus::{LocusOptions, root_locus};
use rail_runtime::model::Model;
use rail_runtime::reference::HandModel;
use rail_runtime::stability::{CriticalOptions, critical_speed};

/// Process CPU seconds (utime + stime; Linux clock ticks of 1/100 s).
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields after the command name: state is index 0, utime index 11, stime index 12.
    (ticks(11) + ticks(12)) / 100.0
}

fn measure(name: &str, reps: usize, mut f: impl FnMut()) {
    f();
    let (c0, w0) = (cpu_seconds(), Instant::now());
    for _ in 0..reps {
        f();
    }
    let (cpu, wall) = ((cpu_seconds() - c0) / reps as f64, w0.elapsed().as_secs_f64() / reps as f64);
    println!("{name:<28} cpu {:>10.3} ms   wall {:>10.3} ms   ({reps} reps)", cpu * 1e3, wall * 1e3);
}

fn main() {
    let mut model = HandModel::wheelset_chain(9, false);
    model.set_speed(80.0);
    let a = first_order(&model.linear()).expect("M regular");
    measure("eig values (36)", 2000, || {
        std::hint::black_box(eig(&a, Vectors::None).expect("converges"));
    });
    measure("eig left+right (36)", 1000, || {
        std::hint::black_box(eig(&a, Vectors::LeftAndRight).expect("converges"));
    });
    let opts = CriticalOptions::default();
    let c = critical_speed(&mut model, &opts).expect("scan");
    println!("critical speed of the chain: {:?} m/s, {} crossings", c.critical_speed, c.crossings.len());
    measure("critical speed (36)", 40, || {
        std::hint::black_box(critical_speed(&mut model, &opts).expect("scan"));
    });
    let lopts = LocusOptions { range: None, points: 1000 };
    measure("locus 1000 points (36)", 4, || {
        std::hint::black_box(root_locus(&mut model, &lopts).expect("locus"));
    });
}
