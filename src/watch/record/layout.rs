//! The default blueprint: the packing large, the stress–strain and volume curves and the time
//! series beside it, the event log and the scenario below, the time cursor following the live end.

use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel, Spatial2DView, Tabs,
    TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

/// The layout every recording carries (as its default: a user's own layout is kept).
pub fn blueprint() -> Blueprint {
    let packing: ContainerLike = Spatial2DView::new("packing").with_origin("world").into();
    let stress_curve: ContainerLike = Spatial2DView::new("(σzz − σxx)/p ×10 vs −ε_zz %")
        .with_origin("curves/stress")
        .into();
    let volume_curve: ContainerLike = Spatial2DView::new("ε_v % vs −ε_zz %")
        .with_origin("curves/volume")
        .into();
    let side = Vertical::new([
        Horizontal::new([stress_curve, volume_curve]).into(),
        TimeSeriesView::new("stresses (N/m)")
            .with_origin("plots/stress")
            .into(),
        Tabs::new([
            TimeSeriesView::new("strains")
                .with_origin("plots/strain")
                .into(),
            TimeSeriesView::new("kinetic energy")
                .with_origin("plots/energy")
                .into(),
            TimeSeriesView::new("contacts per disk")
                .with_origin("plots/contacts")
                .into(),
            TimeSeriesView::new("parameters")
                .with_origin("plots/parameters")
                .into(),
            TimeSeriesView::new("frames dropped")
                .with_origin("plots/recorder")
                .into(),
        ])
        .into(),
    ]);
    let top = Horizontal::new([packing, side.into()]).with_column_shares([3.0, 2.0]);
    let bottom = Tabs::new([
        TextLogView::new("events").with_origin("log").into(),
        TextDocumentView::new("scenario")
            .with_origin("scenario")
            .into(),
    ]);
    Blueprint::new(Vertical::new([top.into(), bottom.into()]).with_row_shares([4.0, 1.0]))
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline("sim_time")
                .with_play_state(rerun::blueprint::components::PlayState::Following),
        )
}
