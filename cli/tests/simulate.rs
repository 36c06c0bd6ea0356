//! `rail simulate` on the real binary: the suspended wheelset decays below its critical speed
//! and grows above it (seed eq. 6: V_cr = √(τ d r0/γ), τ = 2 ky/m = 2000 s⁻² with the model's
//! ky = 1.5 MN/m, m = 1500 kg, so V_cr = √13500 ≈ 116.19 m/s), and bad input exits 2.

use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn rail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rail")).args(args).current_dir(repo()).output().expect("the rail binary runs")
}

fn simulate(speed: &str) -> Value {
    let args =
        ["simulate", "models/wheelset_suspended.rail", "--speed", speed, "--t-end", "3", "--init", "y=1e-3", "--json"];
    let out = rail(&args);
    assert!(out.status.success(), "rail {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// max |y| over t > 2 s (the last second of the 3 s run).
fn late_peak(v: &Value) -> f64 {
    let coords = v["coords"].as_array().unwrap();
    let iy = coords.iter().position(|c| c == "y").expect("a coordinate y");
    let t = v["t"].as_array().unwrap();
    let q = v["q"].as_array().unwrap();
    assert_eq!(t.len(), q.len());
    t.iter()
        .zip(q)
        .filter(|(t, _)| t.as_f64().unwrap() > 2.0)
        .map(|(_, q)| q[iy].as_f64().unwrap().abs())
        .fold(0.0, f64::max)
}

#[test]
fn wheelset_decays_below_and_grows_above_the_critical_speed() {
    let slow = simulate("30");
    assert_eq!(slow["t"].as_array().unwrap().len(), 1001, "T/1000 sampling gives 1001 samples");
    assert_eq!(slow["t"][0], 0.0);
    assert_eq!(slow["q"][0][0], 1e-3);
    assert!(
        slow["steps"].as_u64().unwrap() > 0 && slow["evaluations"].as_u64().unwrap() > slow["steps"].as_u64().unwrap()
    );
    // At 30 m/s the least damped root has Re λ of order −10 1/s: after 2 s the motion is far
    // below 1 % of the 1 mm start.
    let decayed = late_peak(&slow);
    assert!(decayed < 1e-2 * 1e-3, "max |y| over the last second at 30 m/s: {decayed:e}");
    // At 140 m/s (> 116.19 m/s) the hunting mode grows: larger than the start by the end.
    let grows = late_peak(&simulate("140"));
    assert!(grows > 1e-3, "max |y| over the last second at 140 m/s: {grows:e}");
}

#[test]
fn radau_agrees_with_dopri5_and_csv_svg_are_written() {
    let dir = std::env::temp_dir().join(format!("rail-simulate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (csv, svg) = (dir.join("run.csv"), dir.join("run.svg"));
    let base = ["simulate", "models/wheelset_suspended.rail", "--speed", "5", "--t-end", "0.5", "--init", "y=1e-3"];
    let mut a = base.to_vec();
    a.extend([
        "--method",
        "radau",
        "--rtol",
        "1e-9",
        "--atol",
        "1e-12",
        "--csv",
        csv.to_str().unwrap(),
        "--svg",
        svg.to_str().unwrap(),
    ]);
    let out = rail(&a);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("wheelset_suspended at V = 5 m/s") && text.contains("max |q|"), "{text}");
    let table = std::fs::read_to_string(&csv).unwrap();
    let mut lines = table.lines();
    assert_eq!(lines.next().unwrap(), "t,y,psi,dy/dt,dpsi/dt");
    let last: Vec<f64> = table.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(last[0], 0.5);
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    let mut b = base.to_vec();
    b.extend(["--rtol", "1e-9", "--atol", "1e-12", "--json"]);
    let out = rail(&b);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let y_end = v["q"].as_array().unwrap().last().unwrap()[0].as_f64().unwrap();
    // Two methods at rtol 1e-9 on a ~1 mm solution: agreement to 1e-9 m (global errors of a few
    // hundred local tolerances each).
    assert!((y_end - last[1]).abs() < 1e-9, "dopri5 y(0.5) = {y_end:e}, radau {:e}", last[1]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn unknown_initial_coordinate_is_bad_input() {
    let out = rail(&["simulate", "models/wheelset_suspended.rail", "--speed", "30", "--t-end", "1", "--init", "zz=1"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no coordinate `zz`") && err.contains("y, psi"), "{err}");
}
