//! Property-based fuzzing of what `dem` reads: scenario files, sweep files and restart files,
//! each mutated at random (extreme numbers, NaN and infinities, keys removed, lines repeated,
//! text cut short). Every input ends in a checked scenario, sweep or world, or in a refusal that
//! names the fix (exit 0 or 2): never a panic, never a NaN or an infinity in what `dem check`
//! prints, never a step count beyond 10¹² (a run that would not end). `PROPTEST_CASES` sets the
//! number of inputs; the outcomes are printed (`cargo test --release fuzz -- --nocapture`).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use proptest::prelude::*;

/// Numbers a mutation puts in place of one: degenerate, extreme, and plausible.
const NUMBERS: [&str; 16] = [
    "0",
    "0.0",
    "-1.0",
    "1e-320",
    "1e-300",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e12",
    "123456789",
    "0.5",
    "2",
    "1e-7",
    "\"x\"",
];

/// Inputs per property: `PROPTEST_CASES`, default 96.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(96)
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Every shipped scenario and test scenario.
fn scenario_texts() -> Vec<(PathBuf, String)> {
    let mut out = Vec::new();
    for dir in [
        "scenarios",
        "scenarios/paper",
        "scenarios/stability",
        "tests/data",
    ] {
        for e in std::fs::read_dir(root().join(dir)).unwrap() {
            let p = e.unwrap().path();
            let text = std::fs::read_to_string(&p).unwrap_or_default();
            if p.extension().is_some_and(|x| x == "toml") && !text.contains("base =") {
                out.push((p, text));
            }
        }
    }
    out.sort();
    out
}

/// One mutation of a text, chosen by `(kind, at, pick)`.
fn mutate(text: &str, (kind, at, pick): (u8, usize, usize)) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let k = at % lines.len().max(1);
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match kind % 6 {
        // A value replaced by another number (or a string).
        0 | 1 => {
            if let Some((key, _)) = lines
                .get(k)
                .and_then(|l| l.split('#').next()?.split_once('='))
            {
                if !key.trim().is_empty() && !lines[k].contains('{') {
                    out[k] = format!("{key}= {}", NUMBERS[pick % NUMBERS.len()]);
                }
            }
        }
        // A list's entries replaced by numbers.
        2 => {
            if let Some((key, value)) = lines.get(k).and_then(|l| l.split_once('=')) {
                if value.contains('[') {
                    let n = value.matches(',').count() + 1 + pick % 2;
                    let v: Vec<&str> = (0..n).map(|i| NUMBERS[(pick + i) % 10]).collect();
                    out[k] = format!("{key}= [{}]", v.join(", "));
                }
            }
        }
        // A line removed, or repeated.
        3 => {
            if k < out.len() {
                out.remove(k);
            }
        }
        4 => {
            if let Some(l) = lines.get(k) {
                out.insert(k, l.to_string());
            }
        }
        // The text cut short.
        _ => {
            let cut: String = text.chars().take(pick % (text.len() + 1)).collect();
            return cut;
        }
    }
    out.join("\n")
}

/// True when `text` holds a number of 20 or more digits in a row.
fn long_number(text: &str) -> bool {
    let mut run = 0;
    for c in text.chars() {
        run = if c.is_ascii_digit() { run + 1 } else { 0 };
        if run >= 20 {
            return true;
        }
    }
    false
}

static SCENARIOS: [AtomicUsize; 3] = [
    AtomicUsize::new(0),
    AtomicUsize::new(0),
    AtomicUsize::new(0),
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn a_mutated_scenario_is_checked_or_refused_with_a_fix_never_a_panic_or_nan(
        which in 0usize..1000,
        mutations in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..4),
    ) {
        let texts = scenario_texts();
        let (path, text) = &texts[which % texts.len()];
        let text = mutations.iter().fold(text.clone(), |t, &m| mutate(&t, m));
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            dem::io::scenario::Scenario::from_text(path, &text).map(|s| (dem::app::check_report(&s), s.steps, s.dt))
        }));
        let outcome = outcome.unwrap_or_else(|_| panic!("panicked on:\n{text}"));
        match outcome {
            Ok((report, steps, dt)) => {
                SCENARIOS[0].fetch_add(1, Ordering::Relaxed);
                prop_assert!(!report.contains("NaN") && !report.contains("inf"), "check prints NaN/inf for:\n{text}\n{report}");
                prop_assert!(steps as f64 <= 1e12 && dt > 0.0 && dt.is_finite(), "{steps} steps of {dt} s for:\n{text}");
            }
            Err(e) => {
                SCENARIOS[1].fetch_add(1, Ordering::Relaxed);
                let m = e.to_string();
                prop_assert!(m.contains("fix:") && !long_number(&m), "refusal without a fix or with a long number: {m}");
            }
        }
        SCENARIOS[2].fetch_add(1, Ordering::Relaxed);
        if SCENARIOS[2].load(Ordering::Relaxed) % 32 == 0 {
            eprintln!("fuzzed scenarios: {} accepted, {} refused", SCENARIOS[0].load(Ordering::Relaxed), SCENARIOS[1].load(Ordering::Relaxed));
        }
    }

    #[test]
    fn a_mutated_sweep_is_loaded_or_refused_with_a_fix_never_a_panic(
        mutations in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..4),
        name in prop::sample::select(vec!["p100", "..", ".", "a/b", "fits.json", "", "x-1_2.3", "preparations", "ü"]),
    ) {
        let base = root().join("scenarios/paper/biaxial-mu05.toml");
        let text = format!("base = \"{}\"\n\n[[run]]\nname = \"{name}\"\npressure = 50.0\nperiod = 0.2\nseed = 3\n\n[[run]]\nname = \"q\"\nmu = 0.3\nkc = 1000.0\n", base.display());
        let text = mutations.iter().fold(text, |t, &m| mutate(&t, m));
        let dir = std::env::temp_dir().join(format!("dem-fuzz-sweep-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("sweep-{:x}.toml", text.len() ^ (mutations[0].1 & 0xffff)));
        std::fs::write(&path, &text).unwrap();
        let outcome = catch_unwind(AssertUnwindSafe(|| dem::experiments::sweep::load(&path).map(|s| s.scenarios.iter().map(|s| s.steps).max())));
        let outcome = outcome.unwrap_or_else(|_| panic!("panicked on:\n{text}"));
        match outcome {
            Ok(steps) => prop_assert!(steps.is_some_and(|s| s as f64 <= 1e12)),
            Err(e) => {
                let m = format!("{e:#}");
                prop_assert!(e.chain().any(|c| c.is::<dem::io::error::BadInput>()), "not bad input (exit 2): {m}");
                prop_assert!(m.contains("fix:") && !long_number(&m), "refusal without a fix or with a long number: {m}");
            }
        }
    }
}

/// The restart file of a small frictional, cohesive world with walls, after some steps.
fn restart_json() -> serde_json::Value {
    let s =
        dem::io::scenario::Scenario::load(root().join("scenarios/cohesive-settling.toml")).unwrap();
    let mut w = s.world();
    w.run(200).unwrap();
    let dir = std::env::temp_dir().join(format!("dem-fuzz-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("restart.json");
    dem::io::restart::save(&w, &path).unwrap();
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// One mutation of a JSON value at the `at`-th node (depth first): a number replaced, an array
/// entry removed or repeated, an object key removed.
fn mutate_json(v: &mut serde_json::Value, at: &mut usize, pick: usize) -> bool {
    use serde_json::Value;
    if *at == 0 {
        match v {
            Value::Number(_) => {
                *v = match pick % 6 {
                    0 => serde_json::json!(0),
                    1 => serde_json::json!(-1.0),
                    2 => serde_json::json!(1e308),
                    3 => serde_json::json!(u32::MAX),
                    4 => Value::Null,
                    _ => serde_json::json!(1e-320),
                }
            }
            Value::Array(a) if !a.is_empty() => {
                let k = pick % a.len();
                match pick % 2 {
                    0 => drop(a.remove(k)),
                    _ => a.insert(k, a[k].clone()),
                }
            }
            Value::Object(o) if !o.is_empty() => {
                let key = o.keys().nth(pick % o.len()).unwrap().clone();
                o.remove(&key);
            }
            _ => *v = serde_json::json!(pick as f64),
        }
        return true;
    }
    *at -= 1;
    match v {
        Value::Array(a) => a.iter_mut().any(|x| mutate_json(x, at, pick)),
        Value::Object(o) => o.values_mut().any(|x| mutate_json(x, at, pick)),
        _ => false,
    }
}

/// Nodes of a JSON value.
fn nodes(v: &serde_json::Value) -> usize {
    1 + match v {
        serde_json::Value::Array(a) => a.iter().map(nodes).sum(),
        serde_json::Value::Object(o) => o.values().map(nodes).sum(),
        _ => 0,
    }
}

static RESTARTS: [AtomicUsize; 2] = [AtomicUsize::new(0), AtomicUsize::new(0)];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    #[test]
    fn a_mutated_restart_file_resumes_or_is_refused_as_bad_input_never_a_panic(
        mutations in prop::collection::vec((any::<usize>(), any::<usize>()), 1..4),
    ) {
        let mut v = restart_json();
        // Mostly the world's arrays and indices, where a damaged file had panicked.
        for &(at, pick) in &mutations {
            let mut at = at % nodes(&v);
            mutate_json(&mut v, &mut at, pick);
        }
        let dir = std::env::temp_dir().join(format!("dem-fuzz-restart-{}", std::process::id()));
        let path = dir.join(format!("mutated-{}.json", mutations[0].0 % 997));
        std::fs::write(&path, v.to_string()).unwrap();
        let outcome = catch_unwind(AssertUnwindSafe(|| match dem::io::restart::load(&path) {
            Ok(mut w) => {
                // A world it accepts steps (a blow-up is a diagnosis, not a panic).
                let _ = w.run(20);
                Ok(())
            }
            Err(e) => Err(e),
        }));
        let outcome = outcome.unwrap_or_else(|_| panic!("panicked on a restart file mutated by {mutations:?}"));
        match outcome {
            Ok(()) => { RESTARTS[0].fetch_add(1, Ordering::Relaxed); }
            Err(e) => {
                RESTARTS[1].fetch_add(1, Ordering::Relaxed);
                prop_assert!(e.chain().any(|c| c.is::<dem::io::error::BadInput>()), "not bad input (exit 2): {e:#}");
            }
        }
        let n = RESTARTS[0].load(Ordering::Relaxed) + RESTARTS[1].load(Ordering::Relaxed);
        if n % 32 == 0 {
            eprintln!("fuzzed restarts: {} resumed, {} refused", RESTARTS[0].load(Ordering::Relaxed), RESTARTS[1].load(Ordering::Relaxed));
        }
    }
}
