//! Prints every linear-analysis report (text, then JSON) for the equal-frequency suspended
//! wheelset of seed 2: what `rail eig`, `rail critical`, `rail sensitivity`, `rail subsystems`
//! and `rail lyapunov` will show. `cargo run -p rail-runtime --example linear_reports`

use rail_runtime::eigen::eigen_analysis;
use rail_runtime::lyapunov::{LyapunovOptions, lyapunov_analysis};
use rail_runtime::model::Model;
use rail_runtime::reference::HandModel;
use rail_runtime::sensitivity::{RootSelection, eigenvalue_sensitivities};
use rail_runtime::stability::{CriticalOptions, critical_speed};
use rail_runtime::subsystems::{MirrorPair, subsystems};

fn main() {
    let mut w = HandModel::suspended_wheelset().with("kx", 1.0e6 * 800.0 / 1500.0);
    w.set_speed(60.0);
    let eig = eigen_analysis(&w).expect("eig");
    println!("{eig}\n{}\n", serde_json::to_string(&eig).expect("json"));
    let crit = critical_speed(&mut w, &CriticalOptions::default()).expect("critical");
    println!("{crit}\n{}\n", serde_json::to_string(&crit).expect("json"));
    let sens = eigenvalue_sensitivities(&w, RootSelection::LeastStable(1)).expect("sensitivity");
    println!("{sens}\n");
    let chain = HandModel::wheelset_chain(3, false);
    let pairs = [MirrorPair { a: 0, b: 4, sign: 1.0 }, MirrorPair { a: 1, b: 5, sign: 1.0 }];
    let dec = subsystems(&chain, Some(&pairs)).expect("subsystems");
    println!("{dec}\n{}\n", serde_json::to_string(&dec).expect("json"));
    let lya = lyapunov_analysis(&w, &LyapunovOptions { q: None, clearance: Some((0, 0.008)) }).expect("lyapunov");
    println!("{lya}");
}
