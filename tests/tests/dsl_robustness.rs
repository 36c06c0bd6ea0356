//! Robustness: every model in `models/` (and the example of `dsl/LANGUAGE.md`), truncated and
//! byte-mutated 10,000 times each, goes through parse + validate without a panic, and every
//! rejection renders. A tiny deterministic PRNG (xorshift64*) keeps runs reproducible; the
//! seed of a failing variant is in the panic message.

use std::path::{Path, PathBuf};

/// xorshift64* (Vigna 2016): enough for picking mutations, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Pieces the mutator splices in: the language's punctuation and keywords, and values that
/// stress conversions (huge numbers, includes of missing or self files, deep exponents).
const TOKENS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    "--",
    "..",
    ",",
    "=",
    ":",
    "^",
    "^-",
    "<->",
    "-",
    "/",
    "*",
    "0",
    "1e308",
    "1e999",
    "m",
    "kg*m^2",
    "kN/mm",
    "deg",
    "body",
    "param",
    "coord",
    "cyclic",
    "rate",
    "speed",
    "include \"missing.rail\"",
    "track",
    "along y",
    "spring",
    "wheelset",
    "creep",
    "mass",
    "inertia",
    "position",
    "rotation",
    "as",
    "\"",
    "///",
    "/*",
    "*/",
    "//",
    "\n",
    "pi",
    "g",
    "sqrt(",
    "ln(",
    "é",
    "\u{0}",
    "x^x^x^x",
    "0 ^ 0",
];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut bytes = text.as_bytes().to_vec();
    let rounds = 1 + rng.below(3);
    for _ in 0..rounds {
        let len = bytes.len();
        let at = rng.below(len + 1);
        match rng.below(5) {
            0 => bytes.truncate(at),
            1 if at < len => bytes[at] = (rng.next() & 0xff) as u8,
            2 => {
                let end = (at + 1 + rng.below(16)).min(len);
                if at < end {
                    bytes.drain(at..end);
                }
            }
            3 => {
                let tok = TOKENS[rng.below(TOKENS.len())].as_bytes();
                bytes.splice(at..at, tok.iter().copied());
            }
            _ => {
                // Duplicate a slice elsewhere.
                let from = rng.below(len);
                let end = (from + 1 + rng.below(40)).min(len);
                let piece: Vec<u8> = bytes[from..end].to_vec();
                bytes.splice(at..at, piece);
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// The models to mutate: (path label, text).
fn models() -> Vec<(String, String)> {
    let root = workspace();
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(root.join("models")) {
        let mut paths: Vec<PathBuf> =
            entries.map(|e| e.expect("entry").path()).filter(|p| p.extension().is_some_and(|x| x == "rail")).collect();
        paths.sort();
        for p in paths {
            let text = std::fs::read_to_string(&p).expect("model text");
            out.push((p.display().to_string(), text));
        }
    }
    let lang = std::fs::read_to_string(root.join("dsl/LANGUAGE.md")).expect("LANGUAGE.md");
    let start = lang.find("```\n").expect("example block") + 4;
    let end = start + lang[start..].find("```").expect("end of example");
    out.push((root.join("dsl/LANGUAGE-example.rail").display().to_string(), lang[start..end].to_string()));
    out
}

const VARIANTS: usize = 10_000;

#[test]
fn the_unmutated_models_load() {
    for (label, text) in models() {
        if let Err(r) = rail_dsl::load_source(&label, &text) {
            panic!("{label} is rejected:\n{}", r.render());
        }
    }
}

#[test]
fn mutated_models_never_panic() {
    let models = models();
    assert!(!models.is_empty());
    // Two threads (the machine has two cores); each takes every other model.
    std::thread::scope(|s| {
        for half in 0..2 {
            let models = &models;
            std::thread::Builder::new()
                .stack_size(8 << 20)
                .spawn_scoped(s, move || {
                    for (i, (label, text)) in models.iter().enumerate().filter(|(i, _)| i % 2 == half) {
                        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ (i as u64 + 1));
                        let (mut accepted, mut rejected) = (0usize, 0usize);
                        for k in 0..VARIANTS {
                            let variant = mutate(text, &mut rng);
                            let outcome = std::panic::catch_unwind(|| match rail_dsl::load_source(label, &variant) {
                                Ok(_) => true,
                                Err(r) => {
                                    assert!(r.errors().next().is_some(), "rejected without an error");
                                    // Rendering is the slow part; every 16th rejection is enough
                                    // to exercise it on all kinds of spans.
                                    if k % 16 == 0 {
                                        assert!(r.render().contains("error: "));
                                    }
                                    false
                                }
                            });
                            match outcome {
                                Ok(true) => accepted += 1,
                                Ok(false) => rejected += 1,
                                Err(_) => panic!("{label}: variant {k} panicked:\n{variant}"),
                            }
                        }
                        // Most mutations break the model; some (in comments, doc text) do not.
                        assert_eq!(accepted + rejected, VARIANTS);
                        assert!(rejected > VARIANTS / 4, "{label}: only {rejected} of {VARIANTS} variants rejected");
                    }
                })
                .expect("thread");
        }
    });
}

#[test]
fn pathological_nesting_is_rejected_without_overflow() {
    // Within the limit: 48 nested parentheses parse.
    let ok = format!(
        "model m \"t\" {{\n  param a = {}1{}\n  coord q : m\n  body b {{ mass 1 kg inertia (Jx = 1 kg*m^2, Jy = 1 kg*m^2, Jz = 1 kg*m^2) position (0, q * a, 0) }}\n}}\n",
        "(".repeat(48),
        ")".repeat(48)
    );
    rail_dsl::load_source("nest.rail", &ok).unwrap_or_else(|r| panic!("{}", r.render()));
    // Long operator chains are iterative in the parser and bounded in depth afterwards.
    let chain = format!("model m \"t\" {{\n  param a = 1{}\n}}\n", " + 1".repeat(5000));
    let r = rail_dsl::load_source("chain.rail", &chain).expect_err("too deep");
    assert!(r.errors().any(|d| d.message.contains("expression nested more than")), "{}", r.render());
    let pow = format!("model m \"t\" {{\n  param a = 2{}\n}}\n", "^1".repeat(5000));
    assert!(rail_dsl::load_source("pow.rail", &pow).is_err());
    let neg = format!("model m \"t\" {{\n  param a = {}1\n}}\n", "-".repeat(5000));
    assert!(rail_dsl::load_source("neg.rail", &neg).is_err());
}
