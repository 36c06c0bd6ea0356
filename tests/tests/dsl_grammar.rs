//! Grammar acceptance per construct, the AST of one sample, and values of the validated IR
//! (SI conversion, let substitution, frames, forward coordinate).

use rail_dsl::ast::{self, ExprKind, Item};
use rail_dsl::ir::{self, Dim, Expr};

/// A body and a coordinate so that construct snippets form a valid model.
const BASE: &str = "  param k = 1 kN/mm\n  coord y : m\n  coord psi : rad\n  cyclic s : m rate 30 m/s\n  body b {\n    mass 1 t\n    inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2)\n    position (s, y, 0)\n    rotation yaw(psi) as box spin(s / (0.5 m))\n  }\n";

fn model(items: &str) -> String {
    format!("model t \"test\" {{\n{BASE}{items}}}\n")
}

fn load(items: &str) -> ir::Model {
    let text = model(items);
    match rail_dsl::load_source("t.rail", &text) {
        Ok(l) => l.model,
        Err(r) => panic!("rejected:\n{}\n{text}", r.render()),
    }
}

#[test]
fn every_construct_is_accepted() {
    let constructs = [
        "  param a = 2 * k in 0 N/m .. 5 MN/m\n  spring s1 b(0, 1 m, 0) -- track(0, 1 m, 0) along y stiffness a\n",
        "  speed V = 120 km/h in 1 m/s .. 100 m/s\n  cyclic beta : rad rate V / (0.45 m) forward\n  coord z : m\n  body c { mass 1 kg inertia (Ixx = 2 kg*m^2, Iyy = 2 kg*m^2, Izz = 2 kg*m^2, Ixy = 1 kg*m^2) position (s, z, 0) rotation roll(z / (1 m)) pitch(0) rotz(0) rotx(0) roty(0) spin(beta) }\n  spring s1 c -- track along z stiffness k * V / V\n",
        "  let twice = 2 * k\n  spring s1 b -- track along x stiffness twice\n",
        "  gravity\n",
        "  gravity 9.81 m/s^2\n",
        "  damper d1 b.box(0, 1 m, 0) -- track(0, 1 m, 0) along y coefficient 20 kN*s/m\n",
        "  spring s3 b(0, 0, 1 m) -- track(0, 0, 1 m) stiffness (kx = k, ky = 2 * k, kz = 0)\n",
        "  damper d3 b -- track coefficient (cx = 1 N*s/m, cz = 2 N*s/m)\n",
        "  spring flange b -- track along y force deadband(clearance = 7 mm, stiffness = 20 MN/m)\n",
        "  spring stop b -- track along y force table(-10 mm : -50 kN, 0 mm : 0 kN, 10 mm : 50 kN)\n",
        "  wheelset b { half_gauge 0.75 m  radius 0.45 m  profile cone(0.05)  creep linear(6 MN) }\n",
        "  wheelset b { half_gauge 0.75 m  radius 0.45 m  profile cone(0.05)  creep linear(6 MN, 5 MN, 1 kN*m, 2 N*m^2) spin_creep on gravitational_stiffness off }\n",
        "  wheelset b { half_gauge 0.75 m radius 0.45 m profile cone(0.05) load 60 kN creep kalker(E = 210 GPa, nu = 0.3, wheel_radius = 0.5 m, rail_radius = 0.3 m) }\n",
        "  wheelset b { half_gauge 0.75 m radius 0.45 m profile cone(0.05) creep dry_friction(f = 6 MN, f1 = 1 MN) }\n",
        "  wheelset b { half_gauge 0.75 m radius 0.45 m profile cone(0.05) load 60 kN creep saturating(f = 6 MN, mu = 0.3) }\n",
        "  input irr = lateral sine(amplitude = 2 mm, wavelength = 20 m)\n",
        "  coord y2 : m\n  mirror y <-> y2, psi <-> -psi\n  body c { mass 1 kg inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2) position (0, y2, 0) }\n  spring s1 b -- c along y stiffness k\n",
        "  /* block\n     comment */ param c = sqrt(4 m^2) / abs(-2 m) + sin(pi / 6) + cos(0) + tan(0) + exp(0) + ln(1) // line\n  spring s1 b -- track along x stiffness c * k\n",
        "  param p = -2^2 + 3 * (1 + 2) / 4 - 1E-3\n  spring s1 b -- track along x stiffness p * k\n",
    ];
    for c in constructs {
        load(c);
    }
}

#[test]
fn values_are_converted_to_si() {
    let m = load(
        "  speed V = 120 km/h in 1 m/s .. 100 m/s\n  param a = 5 deg\n  param c = 20 N*s/m\n  spring s1 b -- track along x stiffness k * a * c / V * (1 m/s) / (1 N*s/m)\n",
    );
    let p = |n: &str| &m.params[m.param_id(n).expect(n).index()];
    // Exact: the conversion multiplies the written value by the unit's factor (one rounding).
    assert_eq!(p("k").value, 1e6); // 1 kN/mm = 1e3 / 1e-3 N/m
    assert_eq!(p("k").dim, Dim::STIFFNESS);
    assert_eq!(p("k").unit, "kN/mm");
    assert_eq!(p("V").value, 120.0 * (1000.0 / 3600.0));
    assert_eq!(p("V").bounds, Some((1.0, 100.0)));
    assert!(p("V").is_speed);
    assert_eq!(m.speed, m.param_id("V"));
    assert_eq!(p("a").value, 5.0 * (std::f64::consts::PI / 180.0));
    assert_eq!(p("c").dim, Dim::DAMPING);
    // 1 t = 1000 kg.
    assert_eq!(m.bodies[0].mass, Expr::Num(1000.0));
}

#[test]
fn lets_are_substituted_and_frames_resolved() {
    let m = load("  let twice = 2 * k\n  spring s1 b.box(0, 1 m, 0) -- track(0, 1 m, 0) along y stiffness twice\n");
    let k = m.param_id("k").expect("k");
    let e = &m.elements[0];
    assert_eq!(
        e.direction,
        ir::Direction::Axis(
            ir::Axis::Y,
            ir::Characteristic::Linear(Expr::Mul(Box::new(Expr::Num(2.0)), Box::new(Expr::Param(k))))
        )
    );
    // `box` is the frame after the first rotation (yaw), before the spin.
    assert_eq!(e.a.frame, ir::FrameRef::Body { body: ir::BodyId(0), after: 1 });
    assert_eq!(e.b.frame, ir::FrameRef::Track);
    assert_eq!(e.a.offset[1], Expr::Num(1.0));
    // The only cyclic coordinate of unit m is the forward one.
    assert_eq!(m.forward(), Some(ir::CyclicId(0)));
    assert_eq!(m.bodies[0].rotations.len(), 2);
    assert_eq!(m.bodies[0].rotations[1].axis, ir::Axis::Y);
}

#[test]
fn creep_laws_fill_their_coefficients() {
    let m = load("  wheelset b { half_gauge 0.75 m  radius 0.45 m  profile cone(0.05)  creep linear(6 MN) }\n");
    let w = &m.wheelsets[0];
    assert_eq!(
        w.creep,
        ir::CreepLaw::Linear { f11: Expr::Num(6e6), f22: Expr::Num(6e6), f23: Expr::Num(0.0), f33: Expr::Num(0.0) }
    );
    assert_eq!(w.profile, ir::Profile::Cone(Expr::Num(0.05)));
    assert_eq!(w.half_gauge, Expr::Num(0.75));
    assert!(!w.spin_creep && !w.gravitational_stiffness);
}

#[test]
fn doc_comments_attach_to_the_next_declaration() {
    let text = "/// The model.\nmodel t \"x\" {\n  /// Wheelset mass.\n  /// In kg.\n  param m = 1 kg\n  param n = 2 kg // not a doc\n}\n";
    let f = rail_dsl::parse(0, text).expect("parses");
    assert_eq!(f.model.as_ref().and_then(|m| m.doc.clone()).as_deref(), Some("The model."));
    let docs: Vec<Option<String>> =
        f.items.iter().map(|i| if let Item::Param(p) = i { p.doc.clone() } else { None }).collect();
    assert_eq!(docs, vec![Some("Wheelset mass.\nIn kg.".to_string()), None]);
}

/// The AST of one sample model: structure, spans and the unit kept as written.
#[test]
fn ast_of_a_sample() {
    let text = "model w \"Wheelset\" {\n  param m = 1500 kg in 1 t .. 2 t\n  coord y : m\n  body axle {\n    mass m\n    inertia (Jx = 700 kg*m^2, Jy = 100 kg*m^2, Jz = 800 kg*m^2)\n    position (0, y, 0)\n    rotation yaw(-y / (1 m)^2 * 1 m) as box\n  }\n  spring lat axle.box(0, 1 m, 0) -- track(0, 1 m, 0) along y stiffness 1 MN/m\n}\n";
    let f = rail_dsl::parse(0, text).expect("parses");
    let header = f.model.expect("model block");
    assert_eq!(header.name.name, "w");
    assert_eq!(header.title.map(|t| t.value).as_deref(), Some("Wheelset"));
    assert_eq!(f.items.len(), 4);

    let Item::Param(p) = &f.items[0] else { panic!("param first") };
    assert_eq!(p.name.name, "m");
    assert_eq!(&text[p.span.start as usize..p.span.end as usize], "param m = 1500 kg in 1 t .. 2 t");
    let ExprKind::Number { value, unit: Some(u) } = &p.value.kind else { panic!("quantity") };
    assert_eq!(*value, 1500.0);
    assert_eq!(u.text(), "kg");
    assert!(p.bounds.is_some());

    let Item::Coord(c) = &f.items[1] else { panic!("coord second") };
    assert_eq!((c.name.name.as_str(), c.unit.text()), ("y", "m".to_string()));

    let Item::Body(b) = &f.items[2] else { panic!("body third") };
    assert_eq!(b.name.name, "axle");
    assert_eq!(b.entries.len(), 4);
    let ast::BodyEntry::Inertia(args, _) = &b.entries[1] else { panic!("inertia") };
    let names: Vec<&str> = args.iter().map(|a| a.name.as_ref().map_or("", |n| n.name.as_str())).collect();
    assert_eq!(names, ["Jx", "Jy", "Jz"]);
    let ast::ExprKind::Number { unit: Some(iu), .. } = &args[0].value.kind else { panic!("inertia quantity") };
    assert_eq!(iu.factors.len(), 2);
    assert_eq!((iu.factors[1].name.name.as_str(), iu.factors[1].exponent), ("m", 2));
    let ast::BodyEntry::Rotation(rots, _) = &b.entries[3] else { panic!("rotation") };
    assert_eq!(rots[0].axis.name, "yaw");
    assert_eq!(rots[0].frame.as_ref().map(|f| f.name.as_str()), Some("box"));
    // -y / (1 m)^2 * 1 m parses as ((-y) / ((1 m)^2)) * (1 m): unary minus binds tighter than
    // `/`, `^` tighter than both.
    let ExprKind::Binary(ast::BinOp::Mul, lhs, _) = &rots[0].angle.kind else { panic!("product") };
    let ExprKind::Binary(ast::BinOp::Div, neg, pow) = &lhs.kind else { panic!("quotient") };
    assert!(matches!(neg.kind, ExprKind::Neg(_)));
    assert!(matches!(pow.kind, ExprKind::Binary(ast::BinOp::Pow, _, _)));

    let Item::Element(e) = &f.items[3] else { panic!("spring fourth") };
    assert_eq!(e.name.name, "lat");
    let ast::FrameRef::Body { body, frame } = &e.a.frame else { panic!("body point") };
    assert_eq!((body.name.as_str(), frame.as_ref().map(|f| f.name.as_str())), ("axle", Some("box")));
    assert!(matches!(e.b.frame, ast::FrameRef::Track(_)));
    assert_eq!(e.along.as_ref().map(|a| a.name.as_str()), Some("y"));
    // Line 10, column 3 is where `spring` starts.
    assert_eq!(rail_dsl::diag::line_col(text, e.span.start as usize), (10, 3));
}

#[test]
fn power_is_right_associative_and_binds_tighter_than_minus() {
    let m = load("  param p = -2^3^2\n  spring s1 b -- track along x stiffness k * p / p\n");
    // -(2^(3^2)) = -512.
    assert_eq!(m.params[m.param_id("p").expect("p").index()].value, -512.0);
}

#[test]
fn json_of_the_ir_round_trips() {
    let m = load("  damper d1 b -- track along y coefficient 20 kN*s/m\n");
    let json = serde_json::to_string(&m).expect("serialise");
    let back: ir::Model = serde_json::from_str(&json).expect("deserialise");
    assert_eq!(back, m);
}
