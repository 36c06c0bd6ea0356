//! `rail simulate` on the real binary: the suspended wheelset decays below its critical speed
//! and grows above it (seed eq. 6: V_cr = √(τ d r0/γ), τ = 2 ky/m = 2000 s⁻² with the model's
//! ky = 1.5 MN/m, m = 1500 kg, so V_cr = √13500 ≈ 116.19 m/s), and bad input exits 2.

use std::path::PathBuf;

use serde_json::Value;

mod common;
use common::{rail, repo};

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

/// The suspended wheelset with a lateral track irregularity `y_t = a sin(2π x/L)`, a = 1 mm,
/// L = 20 m, written next to the test (models/wheelset_suspended.rail plus one `input` line).
fn wheelset_on_sine_track(dir: &std::path::Path) -> PathBuf {
    let base = std::fs::read_to_string(repo().join("models/wheelset_suspended.rail")).unwrap();
    let end = base.rfind('}').expect("the model ends with `}`");
    let text = format!(
        "{}  /// Lateral track irregularity.\n  input rails = lateral sine(amplitude = 1 mm, wavelength = 20 m)\n}}\n",
        &base[..end]
    );
    let path = dir.join("wheelset_sine_track.rail");
    std::fs::write(&path, text).unwrap();
    path
}

/// `(|z|, arg z)` of the least-squares fit `s sin(ωt) + c cos(ωt) = |z| sin(ωt + arg z)` to the
/// samples `(t, y)`.
fn fit_sine(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&t, &y) in t.iter().zip(y) {
        let (s, c) = (omega * t).sin_cos();
        (ss, sc, cc, ys, yc) = (ss + s * s, sc + s * c, cc + c * c, ys + y * s, yc + y * c);
    }
    let det = ss * cc - sc * sc;
    let (a, b) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
    (a.hypot(b), b.atan2(a))
}

#[test]
fn sinusoidal_track_gives_the_linear_forced_response() {
    use nalgebra::{Complex, DMatrix, DVector};
    let dir = std::env::temp_dir().join(format!("rail-simulate-forced-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = wheelset_on_sine_track(&dir);
    let model = model.to_str().unwrap();
    // V = 30 m/s, far below V_cr = 116.19 m/s; ω = 2πV/L = 3π rad/s (1.5 Hz).
    let (speed, wavelength, amplitude) = (30.0_f64, 20.0_f64, 1e-3_f64);
    let omega = 2.0 * std::f64::consts::PI * speed / wavelength;
    let t_end = 4.0;
    let args = [
        "simulate", model, "--speed", "30", "--t-end", "4", "--dt", "0.002", "--rtol", "1e-9", "--atol", "1e-12",
        "--json",
    ];
    let out = rail(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();

    // Linear frequency response from `rail linear`: M q̈ + B q̇ + C q = F y_t. The input enters
    // only through the rolling-radius difference γ(y − y_t) (the axle-box springs hold to the
    // track frame, which stays put, and the lateral creepage ẏ/V − ψ has no ẏ_t since the rails
    // do not move), i.e. with the yaw row's contact stiffness: F = (0, C_ψy), C_ψy = 2 f d γ/r0
    // = 2·6e6·0.75·0.05/0.45 = 1e6 N. Then q = Im(H a e^{iωt}), H = (C − ω²M + iωB)⁻¹ F.
    let lin = rail(&["linear", model, "--speed", "30", "--json"]);
    assert!(lin.status.success(), "{}", String::from_utf8_lossy(&lin.stderr));
    let lin: Value = serde_json::from_slice(&lin.stdout).unwrap();
    let mat = |k: &str| {
        let rows = lin[k].as_array().unwrap();
        let n = rows.len();
        DMatrix::from_fn(n, n, |i, j| rows[i][j].as_f64().unwrap())
    };
    let (m, b, c) = (mat("M"), mat("B"), mat("C"));
    // 2 f d γ / r0 with f = 6e6 N, d = 0.75 m, γ = 0.05, r0 = 0.45 m; a handful of roundings.
    assert!((c[(1, 0)] - 1e6).abs() < 1e-6, "C_psi,y = {}", c[(1, 0)]);
    let z = DMatrix::from_fn(2, 2, |i, j| Complex::new(c[(i, j)] - omega * omega * m[(i, j)], omega * b[(i, j)]));
    let f = DVector::from_vec(vec![Complex::new(0.0, 0.0), Complex::new(c[(1, 0)], 0.0)]);
    let h = z.lu().solve(&f).expect("Z(iω) is regular away from the roots");

    // The slowest free mode decays at Re λ = −6.94 1/s (`rail eig` at 30 m/s): over the first
    // 4 − 4/3 s the start-up transient falls by exp(−6.94·2.67) ≈ 1e-8, so the last two input
    // periods (2L/V = 4/3 s) hold the forced response alone.
    let t: Vec<f64> = v["t"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let from = t.iter().position(|&s| s >= t_end - 2.0 * wavelength / speed - 1e-12).unwrap();
    for (k, name) in ["y", "psi"].iter().enumerate() {
        let q: Vec<f64> = v["q"].as_array().unwrap()[from..].iter().map(|x| x[k].as_f64().unwrap()).collect();
        let (amp, phase) = fit_sine(&t[from..], &q, omega);
        let (want, want_phase) = (amplitude * h[k].norm(), h[k].arg());
        // Transient 1e-8, integration at rtol 1e-9, and the geometric nonlinearity of the
        // derived equations (relative ψ² ≈ 1e-7 at |ψ| ≈ 3e-4): 1e-5 relative, 1e-5 rad.
        assert!((amp - want).abs() < 1e-5 * want, "{name}: amplitude {amp:e}, |H(iω)| a = {want:e}");
        assert!((phase - want_phase).abs() < 1e-5, "{name}: phase {phase}, arg H = {want_phase}");
    }
    // |H_y| a = 0.827 mm: the lateral amplitude is of the order of the irregularity (below the
    // first natural frequency, 1.94 Hz, the wheelset follows the rails' rolling-radius input).
    assert!((amplitude * h[0].norm() - 8.268e-4).abs() < 1e-6);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn no_progress_bar_in_a_pipe() {
    // stderr is a pipe here: even `--progress` must not draw.
    let out = rail(&["simulate", "models/wheelset_suspended.rail", "--speed", "30", "--t-end", "0.2", "--progress"]);
    assert!(out.status.success());
    assert!(out.stderr.is_empty(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
}
