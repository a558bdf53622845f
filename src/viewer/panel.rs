//! The control panel: sliders and buttons that become [`Command`]s, and the status.

use std::path::PathBuf;

use rerun::external::egui;

use crate::io::scenario::ColourField;
use crate::io::scenario::{Cadence, Display};
use crate::viewer::session::{Command, Status};

/// The panel's own state: what the sliders show.
pub struct Controls {
    synced: bool,
    kc_over_k2: f64,
    mu_s: f64,
    mu_d: f64,
    mu_together: bool,
    period: f64,
    pressure: f64,
    record_every: u64,
    display: Display,
    state_file: String,
}

impl Controls {
    /// Controls starting from the recording's looks and rate.
    pub fn new(display: Display, cadence: Cadence) -> Self {
        Controls {
            synced: false,
            kc_over_k2: 0.0,
            mu_s: 0.0,
            mu_d: 0.0,
            mu_together: true,
            period: 1.0,
            pressure: 100.0,
            record_every: match cadence {
                Cadence::Steps(k) => k,
                Cadence::Time(_) => 2000,
            },
            display,
            state_file: "out/view-state.json".into(),
        }
    }

    /// Draws the panel; returns the commands the user gave this frame.
    pub fn ui(&mut self, ui: &mut egui::Ui, s: &Status) -> Vec<Command> {
        let mut out = Vec::new();
        if !self.synced && s.particles > 0 {
            self.kc_over_k2 = if s.k2 > 0.0 { s.kc / s.k2 } else { 0.0 };
            (self.mu_s, self.mu_d) = (s.mu_s, s.mu_d);
            self.mu_together = s.mu_s == s.mu_d;
            self.period = if s.period > 0.0 { s.period } else { 1.0 };
            self.pressure = if s.pressure > 0.0 { s.pressure } else { 100.0 };
            self.synced = true;
        }
        ui.heading("dem");
        status_grid(ui, s);
        if !s.message.is_empty() {
            ui.colored_label(egui::Color32::from_rgb(220, 120, 40), &s.message);
        }
        ui.separator();

        ui.horizontal(|ui| {
            if s.paused {
                if ui.button("▶ Resume").clicked() {
                    out.push(Command::Resume);
                }
                if ui.button("Step").on_hover_text("one time step").clicked() {
                    out.push(Command::Step(1));
                }
                if ui.button("Step 100").clicked() {
                    out.push(Command::Step(100));
                }
            } else if ui.button("⏸ Pause").clicked() {
                out.push(Command::Pause);
            }
        });
        ui.horizontal(|ui| {
            if ui
                .button("Reset")
                .on_hover_text(
                    "back to the prepared packing; loading restarts with the current parameters",
                )
                .clicked()
            {
                out.push(Command::ResetToPrepared);
            }
            if ui.button("Save state").clicked() {
                out.push(Command::Save(PathBuf::from(&self.state_file)));
            }
            if ui.button("Restart from").clicked() {
                out.push(Command::Restart(PathBuf::from(&self.state_file)));
            }
        });
        ui.add(egui::TextEdit::singleline(&mut self.state_file).hint_text("restart file (.json)"));
        ui.separator();

        ui.strong("Contact law");
        if s.k2 > 0.0 {
            let r = ui.add(
                egui::Slider::new(&mut self.kc_over_k2, 0.0..=1.0)
                    .text("cohesion kc/k2")
                    .fixed_decimals(3),
            );
            if committed(&r) {
                out.push(Command::Cohesion(self.kc_over_k2 * s.k2));
            }
        }
        ui.checkbox(&mut self.mu_together, "μs = μd");
        let r = ui.add(
            egui::Slider::new(&mut self.mu_s, 0.0..=1.5)
                .text("friction μs")
                .fixed_decimals(2),
        );
        let mut changed = committed(&r);
        if self.mu_together {
            self.mu_d = self.mu_s;
        } else {
            let r = ui.add(
                egui::Slider::new(&mut self.mu_d, 0.0..=1.5)
                    .text("friction μd")
                    .fixed_decimals(2),
            );
            changed |= committed(&r);
            self.mu_d = self.mu_d.min(self.mu_s);
        }
        if changed {
            out.push(Command::Friction {
                mu_s: self.mu_s,
                mu_d: self.mu_d,
            });
        }
        ui.separator();

        if s.period > 0.0 {
            ui.strong("Loading");
            let r = ui.add(
                egui::Slider::new(&mut self.period, 0.005..=20.0)
                    .logarithmic(true)
                    .text("period T (s)"),
            );
            if committed(&r) {
                out.push(Command::Period(self.period));
            }
            ui.label(format!(
                "peak strain rate 0.15·π/T = {:.3} 1/s",
                0.15 * std::f64::consts::PI / self.period
            ));
        }
        if s.pressure > 0.0 {
            let r = ui.add(
                egui::Slider::new(&mut self.pressure, 1.0..=2000.0)
                    .logarithmic(true)
                    .text("side pressure p (N/m)"),
            );
            if committed(&r) {
                out.push(Command::Pressure(self.pressure));
            }
        }
        ui.separator();

        ui.strong("Recording");
        let r = ui.add(
            egui::Slider::new(&mut self.record_every, 1..=100_000)
                .logarithmic(true)
                .text("steps per frame"),
        );
        if committed(&r) {
            out.push(Command::RecordEvery(Cadence::Steps(self.record_every)));
        }
        let before = self.display;
        egui::ComboBox::from_label("colour by")
            .selected_text(self.display.colour.name())
            .show_ui(ui, |ui| {
                for c in ColourField::ALL {
                    ui.selectable_value(&mut self.display.colour, c, c.name());
                }
            });
        ui.checkbox(&mut self.display.contacts, "force chains");
        let r = ui.add(
            egui::Slider::new(&mut self.display.contact_force_min, 0.0..=3.0)
                .text("only |f_n| ≥ × mean"),
        );
        if self.display != before && (!r.dragged() || r.drag_stopped()) {
            out.push(Command::Display(self.display));
        }
        out
    }
}

/// A slider change to send: at the end of a drag, or a click / keyboard change.
fn committed(r: &egui::Response) -> bool {
    r.drag_stopped() || (r.changed() && !r.dragged())
}

fn status_grid(ui: &mut egui::Ui, s: &Status) {
    egui::Grid::new("dem-status").num_columns(2).show(ui, |ui| {
        let mut row = |k: &str, v: String| {
            ui.label(k);
            ui.monospace(v);
            ui.end_row();
        };
        row(
            "phase",
            format!("{}{}", s.phase, if s.paused { " (paused)" } else { "" }),
        );
        row("sim time", format!("{:.5} s", s.time));
        row("step", s.step.to_string());
        row("steps/s", format!("{:.0}", s.steps_per_second));
        row("real-time factor", format!("{:.2e}", s.real_time_factor));
        row("particles", s.particles.to_string());
        row("contacts", s.contacts.to_string());
        if s.period > 0.0 {
            row("ε_zz", format!("{:+.4}", s.strain_zz));
            row("ε_v", format!("{:+.4}", s.strain_v));
            row("σxx (wall)", format!("{:.2} N/m", s.sigma_xx));
            row("σzz (wall)", format!("{:.2} N/m", s.sigma_zz));
            // The Mohr plane's numbers: the friction the walls' circle mobilises, and how much
            // more shear it can take before it reaches the paper's line for this μ.
            use crate::measure::mohr::{paper_line, MohrCircle};
            let circle = MohrCircle::of_principal(s.sigma_zz, s.sigma_xx);
            row(
                "φ mobilised",
                circle
                    .mobilised_angle_deg()
                    .map_or("–".to_owned(), |a| format!("{a:.1}° (walls, c = 0)")),
            );
            if let Some(line) = paper_line(s.mu_s) {
                row(
                    "to paper's line",
                    format!("{:+.1} N/m of shear", circle.margin_to(&line)),
                );
            }
            let b = &s.band;
            let or_dash = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("–".to_owned(), f);
            row(
                "localisation",
                or_dash(b.localisation, &|i| {
                    format!("{i:.2} (over {:.1} %)", 100.0 * b.window)
                }),
            );
            row(
                "band",
                or_dash(b.acute_angle(), &|a| {
                    format!(
                        "{a:.1}° to horizontal, {:.1} d wide, {:.0} % of the shear{}",
                        b.width.unwrap_or(f64::NAN),
                        100.0 * b.share.unwrap_or(f64::NAN),
                        if b.count > 1 { " (+1 crossing)" } else { "" }
                    )
                }),
            );
        }
        row("frames", format!("{} ({} dropped)", s.frames.0, s.frames.1));
    });
}
