//! The preparation cache and the restart check share work only between runs that would compute
//! the same thing: every field of a scenario either changes the preparation's key (and the
//! loading's), or provably does not matter (the preparation, or the loading, run with the field
//! changed is bit-identical to the one without the change).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use dem::experiments::biaxial;
use dem::io::scenario::{Scenario, ScenarioSpec};
use rayon::prelude::*;
use serde_json::{json, Value};

/// A tiny biaxial scenario that gives every optional field a value where it can.
const COMPLETE: &str = r#"
title = "every field"
[simulation]
dt = 2e-7
duration = 2e-3
output_interval = 4e-4
gravity = [0.0, 0.0]
max_overlap = 0.3
skin = 1.5e-4
integrator = "velocity-verlet"
[contact]
law = "luding"
k1 = 5e4
k2 = 1e5
kc = 1e4
phi_f = 0.05
gamma_n = 0.1
mu = 0.5
kt = 2e4
gamma_t = 0.01
friction_load = "net_plus_adhesion"
[particles]
density = 3.0
[particles.generate]
count = 40
radius = [0.5e-3, 1.5e-3]
seed = 3
region = [0.0, 0.0, 0.02, 0.02]
speed = 0.0
[biaxial]
pressure = 100.0
final_strain = 0.1
period = 0.01
wall_mass = 2e-5
wall_damping = 0.5
preparation_speed = 0.1
preparation_wall_mass = 3e-5
preparation_pressure = 150.0
preparation_cohesion = false
relaxed_kinetic_ratio = 1e-2
preparation_max_time = 0.5
[recording]
every_steps = 500
colour = "shear-strain"
contacts = true
contact_force_min = 0.0
strain_radius = 3.0
queue = 4
"#;

/// Fields a biaxial scenario cannot take, and why (the loader refuses them).
const NOT_IN_A_BIAXIAL_SCENARIO: [(&str, &str); 6] = [
    ("walls", "a biaxial scenario makes its own four walls"),
    ("particles.list", "a biaxial scenario generates its disks"),
    (
        "contact.k",
        "the linear law's stiffness; changing the law is `contact.law`",
    ),
    (
        "contact.mu_s",
        "given with mu_d instead of mu: the `contact.mu` mutation covers it",
    ),
    (
        "contact.mu_d",
        "given with mu_s instead of mu: the `contact.mu` mutation covers it",
    ),
    (
        "recording.every_time",
        "only one of every_steps and every_time; `every_steps` covers it",
    ),
];

/// Every leaf of a JSON value, as dotted paths (arrays are leaves: points, ranges, lists).
fn leaves(v: &Value, path: &str, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, v) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                leaves(v, &p, out);
            }
        }
        _ => out.push(path.to_owned()),
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &str) -> &'a mut Value {
    path.split('.').fold(v, |v, k| &mut v[k])
}

/// The scenario with the field at `path` changed to another valid value.
fn mutated(spec: &Value, path: &str) -> Value {
    let mut v = spec.clone();
    match path {
        "contact.law" => {
            let c = get_mut(&mut v, "contact");
            c["law"] = json!("linear");
            c["k"] = json!(1e5);
            for k in ["k1", "k2", "kc", "phi_f"] {
                c[k] = Value::Null;
            }
        }
        "contact.mu" => {
            let c = get_mut(&mut v, "contact");
            c["mu"] = Value::Null;
            c["mu_s"] = json!(0.5);
            c["mu_d"] = json!(0.4);
        }
        "contact.friction_load" => *get_mut(&mut v, path) = json!("absolute_net"),
        "biaxial.preparation_cohesion" => v["biaxial"]["preparation_cohesion"] = json!(true),
        "recording.colour" => *get_mut(&mut v, path) = json!("spin"),
        "title" => *get_mut(&mut v, path) = json!("another title"),
        "simulation.gravity" => *get_mut(&mut v, path) = json!([0.0, -2.0]),
        "particles.generate.radius" => *get_mut(&mut v, path) = json!([0.5e-3, 1.4e-3]),
        "particles.generate.region" => *get_mut(&mut v, path) = json!([0.0, 0.0, 0.021, 0.021]),
        "simulation.dt" => *get_mut(&mut v, path) = json!(1.6e-7),
        "simulation.integrator" => *get_mut(&mut v, path) = json!("predicted"),
        "biaxial.final_strain" => *get_mut(&mut v, path) = json!(0.12),
        _ => {
            let x = get_mut(&mut v, path);
            *x = match x.clone() {
                Value::Bool(b) => json!(!b),
                Value::Number(n) if n.is_u64() => json!(n.as_u64().unwrap() + 1),
                Value::Number(n) => {
                    let f = n.as_f64().unwrap();
                    json!(if f == 0.0 { 0.01 } else { 1.25 * f })
                }
                other => panic!(
                    "no mutation for `{path}` = {other}: add one to tests/keys.rs (a new field must be audited)"
                ),
            };
        }
    }
    v
}

fn scenario(v: &Value) -> Scenario {
    let spec: ScenarioSpec = serde_json::from_value(v.clone()).unwrap();
    Scenario::from_spec("complete.toml", COMPLETE, spec).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-keys-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The prepared packing as a restart file's text (every number in its exact form).
fn prepared_state(s: &Scenario, dir: &Path) -> String {
    let w = biaxial::prepared(s, dir, &dem::engine::diagnostics::NEVER).unwrap();
    let path = dir.join("state.json");
    dem::io::restart::save(&w, &path).unwrap();
    std::fs::read_to_string(path).unwrap()
}

/// The loading's series and final state.
fn loading_outputs(s: &Scenario, dir: &Path) -> (String, String) {
    let end = biaxial::run(
        s,
        &dir.join("run"),
        &dir.join("prep"),
        None,
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    assert!(matches!(end, biaxial::End::Done(_)), "{end:?}");
    let read = |f: &str| std::fs::read_to_string(dir.join("run").join(f)).unwrap();
    (read("series.csv"), read("final.csv"))
}

#[test]
fn every_scenario_field_changes_the_preparation_key_or_provably_does_not_change_the_preparation() {
    let spec: ScenarioSpec = toml::from_str(COMPLETE).unwrap();
    let base_value = serde_json::to_value(&spec).unwrap();
    let base = scenario(&base_value);
    let base_state = prepared_state(&base, &scratch("prep-base"));
    let mut paths = Vec::new();
    leaves(&base_value, "", &mut paths);
    // A flag left out of the JSON at its default (so that older keys hold) is still audited.
    paths.push("biaxial.preparation_cohesion".into());
    paths.retain(|p| !NOT_IN_A_BIAXIAL_SCENARIO.iter().any(|(q, _)| q == p));
    let outcomes: Vec<(Option<&str>, Option<&str>)> = paths
        .par_iter()
        .map(|path| {
            let s = scenario(&mutated(&base_value, path));
            if biaxial::preparation_key(&s) != biaxial::preparation_key(&base) {
                return (Some(path.as_str()), None);
            }
            // Same key: the preparation run with the change must be the same, bit for bit.
            let state = prepared_state(&s, &scratch(&format!("prep-{path}")));
            assert!(
                state == base_state,
                "`{path}` does not change the preparation's key but changes the preparation"
            );
            (None, Some(path.as_str()))
        })
        .collect();
    let changed: Vec<&str> = outcomes.iter().filter_map(|o| o.0).collect();
    let shown_irrelevant: Vec<&str> = outcomes.iter().filter_map(|o| o.1).collect();
    // The fields the preparation reads are in its key (gravity had been missing).
    for f in [
        "simulation.gravity",
        "simulation.dt",
        "simulation.skin",
        "simulation.max_overlap",
        "simulation.integrator",
        "contact.k1",
        "contact.k2",
        "contact.phi_f",
        "contact.gamma_n",
        "contact.law",
        "particles.density",
        "particles.generate.count",
        "particles.generate.seed",
        "particles.generate.radius",
        "particles.generate.region",
        "particles.generate.speed",
        "biaxial.pressure",
        "biaxial.preparation_speed",
        "biaxial.preparation_wall_mass",
        "biaxial.preparation_pressure",
        "biaxial.preparation_cohesion",
        "biaxial.relaxed_kinetic_ratio",
        "biaxial.preparation_max_time",
    ] {
        assert!(
            changed.contains(&f),
            "`{f}` should change the preparation key; changed: {changed:?}"
        );
    }
    // … and the loading's own parameters are shared (one preparation per packing), the side
    // wall's mass too when the preparation has walls of its own mass.
    for f in [
        "biaxial.wall_mass",
        "contact.kc",
        "contact.mu",
        "contact.kt",
        "biaxial.period",
        "biaxial.final_strain",
    ] {
        assert!(
            shown_irrelevant.contains(&f),
            "`{f}` should share the preparation; shared: {shown_irrelevant:?}"
        );
    }
    // Without `preparation_wall_mass` the preparation's walls have the loading's mass.
    let mut own = base_value.clone();
    own["biaxial"]["preparation_wall_mass"] = Value::Null;
    assert_ne!(
        biaxial::preparation_key(&scenario(&own)),
        biaxial::preparation_key(&scenario(&mutated(&own, "biaxial.wall_mass"))),
        "`biaxial.wall_mass` sets the preparation's walls when preparation_wall_mass is not given"
    );
}

#[test]
fn every_scenario_field_changes_the_loading_key_or_provably_does_not_change_the_loading() {
    let spec: ScenarioSpec = toml::from_str(COMPLETE).unwrap();
    let base_value = serde_json::to_value(&spec).unwrap();
    let base = scenario(&base_value);
    let (base_series, base_final) = loading_outputs(&base, &scratch("load-base"));
    let mut paths = Vec::new();
    leaves(&base_value, "", &mut paths);
    // A flag left out of the JSON at its default (so that older keys hold) is still audited.
    paths.push("biaxial.preparation_cohesion".into());
    paths.retain(|p| !NOT_IN_A_BIAXIAL_SCENARIO.iter().any(|(q, _)| q == p));
    let mut unchanged: Vec<&str> = paths
        .par_iter()
        .filter_map(|path| {
            let s = scenario(&mutated(&base_value, path));
            if biaxial::loading_key(&s) != biaxial::loading_key(&base) {
                return None;
            }
            let (series, last) = loading_outputs(&s, &scratch(&format!("load-{path}")));
            if path == "simulation.duration" {
                // The key leaves out the length on purpose: a longer run continues the same one.
                assert!(series.starts_with(&base_series) && series.len() > base_series.len());
            } else {
                assert!(
                    series == base_series && last == base_final,
                    "`{path}` does not change the loading's key but changes the loading"
                );
            }
            Some(path.as_str())
        })
        .collect();
    unchanged.sort();
    assert_eq!(
        unchanged,
        [
            "recording.colour",
            "recording.contact_force_min",
            "recording.contacts",
            "recording.every_steps",
            "recording.queue",
            "recording.strain_radius",
            "simulation.duration",
            "title",
        ],
        "only what a recording shows, the title and the length leave the loading's key alone"
    );
}

#[test]
fn the_preparation_key_of_a_paper_scenario_is_the_one_its_cached_packings_were_saved_under() {
    // Preparation caches outlive versions of dem (the paper runs share them for days): a new
    // optional field must leave the keys of scenarios that do not use it as they were. This is
    // the key of the μ = 0.5 base at p = 100 N/m, seed 1, since the calibrated preparation (J).
    let s = Scenario::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper/biaxial-mu05.toml"),
    )
    .unwrap();
    assert_eq!(biaxial::preparation_key(&s), "b04ac85ced554235");
}
