//! The recorder of a `dem run`, when one is asked for (and built in).

use super::RecordArgs;
use crate::io::scenario::Scenario;
use crate::watch::{Monitor, Unwatched};
#[cfg(feature = "recording")]
use anyhow::Context as _;

/// A recording in progress, or none.
pub struct Maybe {
    #[cfg(feature = "recording")]
    inner: Option<crate::watch::record::Recorder>,
    unwatched: Unwatched,
}

impl Maybe {
    /// The monitor the run loops see.
    pub fn watch(&mut self) -> &mut dyn Monitor {
        #[cfg(feature = "recording")]
        if let Some(r) = self.inner.as_mut() {
            return r;
        }
        &mut self.unwatched
    }

    /// Flushes the recording and says where it is.
    pub fn finish(self, args: &RecordArgs) -> anyhow::Result<()> {
        #[cfg(feature = "recording")]
        if let Some(r) = self.inner {
            let report = r.finish().with_context(|| match &args.save {
                Some(p) => format!(
                    "the recording {} is incomplete: writing it failed (a full disk?)\n  fix: free space on its disk or give --save a file on another one; the run's CSV files are complete",
                    p.display()
                ),
                None => "the recording could not be handed to the viewer in full\n  fix: record with --save FILE.rrd and open it afterwards; the run's CSV files are complete".into(),
            })?;
            let to = match &args.save {
                Some(p) => format!("{} (open it with `rerun {}`)", p.display(), p.display()),
                None => "the viewer".into(),
            };
            eprintln!(
                "recorded {} frames to {to}{}",
                report.frames_sent,
                if report.frames_dropped > 0 {
                    format!("; {} frames dropped because the recorder fell behind (record less often with --record-every)", report.frames_dropped)
                } else {
                    String::new()
                }
            );
        }
        let _ = args;
        Ok(())
    }
}

/// Starts the recorder `args` ask for.
pub fn start(args: &RecordArgs, s: &Scenario) -> anyhow::Result<Maybe> {
    if !args.wanted() {
        return Ok(Maybe {
            #[cfg(feature = "recording")]
            inner: None,
            unwatched: Unwatched,
        });
    }
    #[cfg(not(feature = "recording"))]
    {
        let _ = s;
        anyhow::bail!("this `dem` was built without recording: rebuild with `cargo build --release --features recording` (on by default)")
    }
    #[cfg(feature = "recording")]
    {
        use crate::io::scenario::Cadence;
        use crate::watch::record::{Options, Recorder, Sink};
        let mut sinks = Vec::new();
        if let Some(p) = &args.save {
            crate::io::output::check_writable_file(p, "--save")?;
            sinks.push(Sink::Save(p.clone()));
        }
        if let Some(url) = &args.connect {
            crate::watch::record::check_viewer(url)
                .map_err(|e| crate::io::error::BadInput(format!("{e:#}")))?;
        }
        if args.spawn {
            sinks.push(Sink::Spawn);
        }
        if let Some(url) = &args.connect {
            sinks.push(Sink::Connect(url.clone()));
        }
        let mut options = Options::from_scenario(s, sinks);
        if let Some(k) = args.record_every {
            options.cadence = Cadence::Steps(k);
        }
        if let Some(t) = args.record_dt {
            options.cadence = Cadence::Time(t);
        }
        if let Some(c) = args.colour {
            options.display.colour = c;
        }
        if let Some(f) = &args.fit {
            options.fit = Some(read_fit(f, s)?);
        }
        let world = s.world();
        Ok(Maybe {
            inner: Some(Recorder::start(&options, s, &world)?),
            unwatched: Unwatched,
        })
    }
}

/// The flow function of a sweep's `fits.json` (or of the sweep's output folder) for the
/// scenario's μ and kc: bad input, naming the file and the fix, when it is not one.
#[cfg(feature = "recording")]
pub(crate) fn read_fit(
    path: &std::path::Path,
    s: &Scenario,
) -> anyhow::Result<crate::watch::record::YieldLine> {
    use crate::io::error::BadInput;
    use crate::measure::ensemble::Fits;
    let file = if path.is_dir() {
        path.join("fits.json")
    } else {
        path.to_owned()
    };
    let fix = "give --fit the fits.json a sweep wrote (`dem sweep SWEEP.toml --out DIR` writes DIR/fits.json), or DIR itself";
    let text = std::fs::read_to_string(&file).map_err(|e| {
        BadInput(format!(
            "--fit {}: cannot read it: {e}\n  fix: {fix}",
            file.display()
        ))
    })?;
    let fits: Fits = serde_json::from_str(&text).map_err(|e| {
        BadInput(format!(
            "--fit {}: not a sweep's fits.json ({e})\n  fix: {fix}",
            file.display()
        ))
    })?;
    let mu = s.law.friction.map_or(0.0, |f| f.mu_s);
    crate::measure::mohr::fitted_line(&fits, mu, s.law.normal.kc()).ok_or_else(|| {
        BadInput(format!(
            "--fit {}: the sweep has no fitted group (a group needs two pressures of one μ and kc)\n  fix: {fix}",
            file.display()
        ))
        .into()
    })
}
