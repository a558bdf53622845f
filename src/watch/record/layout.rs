//! The default blueprint, laid out for the biaxial experiment: the packing large on the left;
//! on the right the paper's figures with axes (stresses and ε_v against the compression, the
//! Mohr plane) and the time series in tabs; the event log and the scenario in a low strip; the
//! time panel folded to its play bar, its cursor following the live end.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView, Tabs,
    TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// The layout every recording carries (as its default: a user's own layout is kept).
pub fn blueprint() -> Blueprint {
    // The root as origin, so that the static flip of `world` (z up) applies to its contents.
    let packing: ContainerLike = Spatial2DView::new("packing (z up)")
        .with_origin("/")
        .with_contents(["world/**"])
        .into();
    let figure = |name: &str, origin: &str| -> ContainerLike {
        Spatial2DView::new(name).with_origin(origin).into()
    };
    let series = |name: &str, origin: &str| -> ContainerLike {
        TimeSeriesView::new(name).with_origin(origin).into()
    };
    let right = Vertical::new([
        Horizontal::new([
            figure("stresses vs compression", "figures/stress"),
            figure("volumetric strain vs compression", "figures/volume"),
        ])
        .into(),
        Horizontal::new([
            figure("Mohr plane", "figures/mohr"),
            Tabs::new([
                series("stresses (N/m) vs time", "plots/stress"),
                series("strains vs time", "plots/strain"),
                series("shear bands", "plots/bands"),
                series("kinetic energy (J)", "plots/energy"),
                series("contacts per disk", "plots/contacts"),
                series("parameters", "plots/parameters"),
                series("frames dropped", "plots/recorder"),
            ])
            .into(),
        ])
        .into(),
    ]);
    let top = Horizontal::new([packing, right.into()]).with_column_shares([5.0, 6.0]);
    let bottom = Tabs::new([
        TextLogView::new("events").with_origin("log").into(),
        TextDocumentView::new("scenario")
            .with_origin("scenario")
            .into(),
    ]);
    Blueprint::new(Vertical::new([top.into(), bottom.into()]).with_row_shares([6.0, 1.0]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline("sim_time")
                .with_play_state(rerun::blueprint::components::PlayState::Following),
        )
}
