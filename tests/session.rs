//! The debugger's command protocol, without a window: every command takes effect at a step
//! boundary and is logged; the physics responds (friction off lowers the deviatoric stress).

use std::path::PathBuf;

use dem::engine::world::World;
use dem::io::scenario::{Cadence, Display};
use dem::io::scenario::{ColourField, Scenario};
use dem::model::contact::NormalModel;
use dem::model::walls::WallControl;
use dem::viewer::session::{Command, Session};
use dem::watch::{Context, Level, Monitor};

use crate::support::state_bits;

/// A monitor that remembers what it was told, with the step it was told at.
#[derive(Default)]
struct Log {
    events: Vec<(u64, String)>,
    params: Vec<(u64, String, f64)>,
    frames: Vec<u64>,
    cadence: Option<Cadence>,
    display: Option<Display>,
}

impl Monitor for Log {
    fn steps_to_frame(&self, _: &World) -> u64 {
        u64::MAX
    }
    fn frame(&mut self, w: &World, _: &Context) {
        self.frames.push(w.step);
    }
    fn event(&mut self, w: &World, _: Level, text: &str) {
        self.events.push((w.step, text.to_owned()));
    }
    fn parameter(&mut self, w: &World, name: &str, value: f64) {
        self.params.push((w.step, name.to_owned(), value));
    }
    fn set_cadence(&mut self, c: Cadence) {
        self.cadence = Some(c);
    }
    fn set_display(&mut self, d: Display) {
        self.display = Some(d);
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-session-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn session(file: &str, cache: &std::path::Path, log: &mut Log) -> Session {
    let s = Scenario::load(format!("tests/data/{file}")).unwrap();
    Session::new(s, cache, log, Default::default()).unwrap()
}

#[test]
fn every_command_changes_its_parameter_at_a_step_boundary_and_is_logged() {
    let dir = scratch("commands");
    let mut log = Log::default();
    let mut s = session("small-biaxial-fast.toml", &dir, &mut log);
    let start = s.world.step;
    assert_eq!(s.advance(1000, &mut log).unwrap(), 1000);
    let at = s.world.step;
    assert_eq!(at, start + 1000);

    // Parameters: each one changed now, logged at this step, nothing stepped.
    s.apply(&Command::Cohesion(2e4), &mut log).unwrap();
    let NormalModel::Luding(n) = s.world.law.normal else {
        panic!("Luding's law")
    };
    assert_eq!(n.kc, 2e4);
    s.apply(
        &Command::Friction {
            mu_s: 0.4,
            mu_d: 0.3,
        },
        &mut log,
    )
    .unwrap();
    let f = s.world.law.friction.unwrap();
    assert_eq!((f.mu_s, f.mu_d), (0.4, 0.3));
    let (offset, velocity) = (s.world.walls[3].offset, s.world.walls[3].velocity);
    s.apply(&Command::Period(0.04), &mut log).unwrap();
    assert!(
        matches!(s.world.walls[3].control, WallControl::Cosine { period, .. } if period == 0.04)
    );
    s.apply(&Command::Pressure(150.0), &mut log).unwrap();
    assert!(
        matches!(s.world.walls[1].control, WallControl::Stress { pressure, .. } if pressure == 150.0)
    );
    s.apply(&Command::RecordEvery(Cadence::Steps(123)), &mut log)
        .unwrap();
    assert_eq!(log.cadence, Some(Cadence::Steps(123)));
    let d = Display {
        colour: ColourField::Spin,
        contacts: false,
        contact_force_min: 1.0,
        strain_radius: 2.0,
    };
    s.apply(&Command::Display(d), &mut log).unwrap();
    assert_eq!(log.display, Some(d));
    assert_eq!(s.world.step, at, "applying commands does not step");
    let names: Vec<(u64, &str, f64)> = log
        .params
        .iter()
        .map(|(k, n, v)| (*k, n.as_str(), *v))
        .collect();
    assert_eq!(
        names,
        [
            (at, "kc", 2e4),
            (at, "mu_s", 0.4),
            (at, "mu_d", 0.3),
            (at, "period", 0.04),
            (at, "pressure", 150.0),
            (at, "record_every_steps", 123.0)
        ]
    );
    assert!(log
        .events
        .iter()
        .any(|(k, e)| *k == at && e.contains("colour by spin")));

    // The loading rate changed without a jump: same position, speed halved (T doubled).
    s.advance(1, &mut log).unwrap();
    let (offset1, velocity1) = (s.world.walls[3].offset, s.world.walls[3].velocity);
    assert!((offset1 - offset).abs() < 2.0 * velocity.abs() * s.world.settings.dt);
    assert!(
        (velocity1 / velocity - 0.5).abs() < 0.01,
        "speed {velocity} → {velocity1}"
    );

    // Bad values are refused and change nothing.
    assert!(s
        .apply(
            &Command::Friction {
                mu_s: 0.2,
                mu_d: 0.3
            },
            &mut log
        )
        .is_err());
    assert!(s.apply(&Command::Cohesion(-1.0), &mut log).is_err());
    assert!(s.apply(&Command::Period(0.0), &mut log).is_err());
    assert_eq!(s.world.law.friction.unwrap().mu_s, 0.4);

    // Pause: no steps; single steps: exactly as many, each shown.
    s.apply(&Command::Pause, &mut log).unwrap();
    let paused_at = s.world.step;
    assert_eq!(s.advance(500, &mut log).unwrap(), 0);
    s.apply(&Command::Step(1), &mut log).unwrap();
    assert_eq!(s.advance(500, &mut log).unwrap(), 1);
    assert_eq!(s.world.step, paused_at + 1);
    assert_eq!(
        log.frames.last(),
        Some(&(paused_at + 1)),
        "a single step is shown"
    );
    assert_eq!(s.advance(500, &mut log).unwrap(), 0);
    s.apply(&Command::Resume, &mut log).unwrap();
    assert_eq!(s.advance(500, &mut log).unwrap(), 500);

    // Save, go on, restart: back to the saved state exactly.
    let saved = dir.join("saved.json");
    s.apply(&Command::Save(saved.clone()), &mut log).unwrap();
    let bits = state_bits(&s.world);
    let saved_step = s.world.step;
    s.advance(300, &mut log).unwrap();
    s.apply(&Command::Restart(saved), &mut log).unwrap();
    assert_eq!(s.world.step, saved_step);
    assert_eq!(state_bits(&s.world), bits);
    assert!(s.loading.is_some());

    // Reset: the prepared packing, loading restarted with the parameters as they are now.
    s.apply(&Command::ResetToPrepared, &mut log).unwrap();
    assert_eq!(s.world.step, start);
    let NormalModel::Luding(n) = s.world.law.normal else {
        panic!()
    };
    assert_eq!(n.kc, 2e4, "cohesion kept");
    assert!(
        matches!(s.world.walls[3].control, WallControl::Cosine { period, .. } if period == 0.04)
    );
    assert!(
        matches!(s.world.walls[1].control, WallControl::Stress { pressure, .. } if pressure == 150.0)
    );
    let text: Vec<&str> = log.events.iter().map(|(_, e)| e.as_str()).collect();
    for needle in [
        "paused",
        "resumed",
        "state saved to",
        "restarted from",
        "reset to the prepared packing",
    ] {
        assert!(
            text.iter().any(|e| e.contains(needle)),
            "event `{needle}` in {text:?}"
        );
    }
}

/// Mean deviator σzz − σxx (wall stresses) over `steps` steps, sampled every 500.
fn mean_deviator(s: &mut Session, log: &mut Log, steps: u64) -> f64 {
    let mut sum = 0.0;
    let n = steps / 500;
    for _ in 0..n {
        s.advance(500, log).unwrap();
        let (row, _) = s.loading.as_ref().unwrap().row(&s.world);
        sum += row.sigma_zz_wall - row.sigma_xx_wall;
    }
    sum / n as f64
}

#[test]
fn turning_friction_off_mid_run_lowers_the_deviatoric_stress() {
    let dir = scratch("friction");
    let mut log = Log::default();
    let mut with = session("small-biaxial.toml", &dir, &mut log);
    let mut control = session("small-biaxial.toml", &dir, &mut log);
    // To ε_zz ≈ −3 % (past the peak of a dense packing with μ = 0.5), then 25 000 steps more.
    for s in [&mut with, &mut control] {
        s.advance(37_000, &mut log).unwrap();
    }
    let before = mean_deviator(&mut with, &mut log, 2000);
    mean_deviator(&mut control, &mut log, 2000);
    with.apply(
        &Command::Friction {
            mu_s: 0.0,
            mu_d: 0.0,
        },
        &mut log,
    )
    .unwrap();
    assert!(
        with.world.law.friction.is_none(),
        "μ = 0: no tangential work at all"
    );
    let settle = 10_000;
    mean_deviator(&mut with, &mut log, settle);
    mean_deviator(&mut control, &mut log, settle);
    let q_off = mean_deviator(&mut with, &mut log, 15_000);
    let q_on = mean_deviator(&mut control, &mut log, 15_000);
    eprintln!("deviator: before {before:.2}, friction off {q_off:.2}, kept {q_on:.2} N/m");
    assert!(before > 0.0 && q_on > 0.0);
    assert!(
        q_off < 0.6 * q_on,
        "deviator with friction off {q_off:.2} N/m, kept at μ = 0.5 {q_on:.2} N/m (before the change {before:.2})"
    );
}
