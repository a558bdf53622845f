//! `dem view`: the debugger's window on a scenario (run live, steerable) or on a recording.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[cfg(feature = "viewer")]
use crate::io::error::BadInput;
#[cfg(feature = "viewer")]
use crate::io::scenario::Scenario;

pub(crate) fn view(
    target: &Path,
    save: Option<PathBuf>,
    prep_cache: Option<PathBuf>,
    threads: Option<usize>,
    screenshot: Option<(PathBuf, f64)>,
    fit: Option<PathBuf>,
) -> anyhow::Result<ExitCode> {
    #[cfg(not(feature = "viewer"))]
    {
        let _ = (target, save, prep_cache, threads, screenshot, fit);
        anyhow::bail!("this `dem` was built without the viewer: rebuild with default features (`cargo build --release`), or record with `dem run SCENARIO --save FILE.rrd` and open it in `rerun`")
    }
    #[cfg(feature = "viewer")]
    {
        use crate::viewer::window::{self as ui, Screenshot, Source};
        anyhow::ensure!(
            ui::has_display(),
            "no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset)\n  fix: record headless with `dem run {} --save out/run.rrd`, then open the file where there is a display",
            target.display()
        );
        let is_rrd = target.extension().is_some_and(|e| e == "rrd");
        if let Some((path, _)) = &screenshot {
            crate::io::output::check_writable_file(path, "--screenshot")?;
        }
        let source = if is_rrd {
            ui::check_recording(target).map_err(|e| BadInput(format!("{e:#}")))?;
            if save.is_some() || prep_cache.is_some() || fit.is_some() {
                refuse!("--save, --prep-cache and --fit apply to scenarios, not to a recording\n  fix: drop them: a recording is replayed as it was saved (record with `dem run … --fit FITS --save FILE.rrd` to keep a fit in it)");
            }
            Source::Recording(target.to_owned())
        } else {
            let scenario = match Scenario::load(target) {
                Ok(s) => s,
                Err(e) => return Ok(super::check::bad_input(&e)),
            };
            if let Some(p) = &save {
                crate::io::output::check_writable_file(p, "--save")?;
            }
            let fit = match &fit {
                Some(path) => Some(super::recorder::read_fit(path, &scenario)?),
                None => None,
            };
            Source::Scenario {
                scenario: Box::new(scenario),
                cache: prep_cache.unwrap_or_else(|| PathBuf::from("out/preparations")),
                save,
                fit,
            }
        };
        if let Some(t) = threads {
            super::pool::check_threads(t)?;
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build_global()
                .ok();
        }
        let interrupted = ui::view(
            source,
            screenshot.map(|(path, after)| Screenshot { path, after }),
            super::interrupt::install_ctrlc(),
        )?;
        if interrupted {
            eprintln!("interrupted (Ctrl-C): the window closed, the recording (if any) flushed");
            return Ok(ExitCode::from(130));
        }
        Ok(ExitCode::SUCCESS)
    }
}
