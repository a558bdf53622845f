//! The interactive debugger: a scenario stepped on its own thread under the commands of a
//! control panel ([`session`]), and the window that embeds the Rerun viewer beside the panel
//! ([`window`], [`panel`]; feature `viewer`).

pub mod session;

#[cfg(feature = "viewer")]
pub mod panel;
#[cfg(feature = "viewer")]
pub mod window;
