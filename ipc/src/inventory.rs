//! What iceoryx2 holds on this host: the services under a prefix, and nodes whose process died
//! without cleaning up. A clean shutdown leaves neither behind; the launcher and the host checks
//! use this to say so.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use crate::IpcError;

fn listing_failed(what: &'static str, reason: impl core::fmt::Debug) -> IpcError {
    IpcError::Iceoryx {
        what,
        service: "*".into(),
        reason: format!("{reason:?}"),
    }
}

/// The names of the services whose name starts with `prefix/`.
pub fn services_under(prefix: &str) -> Result<Vec<String>, IpcError> {
    let start = format!("{prefix}/");
    let mut found = Vec::new();
    ipc::Service::list(&Config::default(), |details| {
        let name = details.static_details.name().as_str().to_string();
        if name.starts_with(&start) {
            found.push(name);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| listing_failed("list services", e))?;
    found.sort();
    Ok(found)
}

/// The names of nodes whose process has died without removing them.
pub fn dead_nodes() -> Result<Vec<String>, IpcError> {
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&Config::default(), |state| {
        if let NodeState::Dead(view) = state {
            let name = view.details().as_ref().map_or_else(
                || format!("{:?}", view.id()),
                |d| d.name().as_str().to_string(),
            );
            dead.push(name);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| listing_failed("list nodes", e))?;
    Ok(dead)
}
