//! The API's routes: one table of method, path, route and who may ask, which the router, the
//! server's urgent requests and the documentation's test all read.

use crate::error::ApiError;

/// Who may ask for a route.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Access {
    /// The page's own files: any site may link to them.
    Page,
    /// Anyone who passes the door: reads.
    Watch,
    /// Anyone who passes the door, ahead of every other request: the stops.
    Stop,
    /// The client in control only (its secret in `X-Control`).
    Control,
    /// Taking control: anyone, when nobody holds it.
    Take,
}

/// What a request asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Route {
    Page,
    App,
    Style,
    State,
    Scene,
    Events,
    Frame,
    Stream,
    Detections,
    Mask,
    Vision,
    SetVision,
    TakeControl,
    ReleaseControl,
    Ack,
    Stop,
    Jog,
    Move,
    Gripper,
    Teach,
    SortStart,
    SortStop,
    Reconnect,
    Balls,
    Corners,
    Board,
    BoardTouch,
    BoardFit,
    BoardByCamera,
    BoardClear,
    Calibration,
    CalibrationCapture,
    CalibrationSolve,
    CalibrationExtrinsics,
    CalibrationClear,
    /// `/api/plots/NAME`.
    Plot,
}

/// One route: its method, its path (ending in `*`: every path with that beginning), what it
/// is and who may ask.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    pub(crate) method: &'static str,
    pub(crate) path: &'static str,
    pub(crate) route: Route,
    pub(crate) access: Access,
}

const fn entry(method: &'static str, path: &'static str, route: Route, access: Access) -> Entry {
    Entry {
        method,
        path,
        route,
        access,
    }
}

/// Every route the console answers.
pub(crate) const ROUTES: [Entry; 37] = [
    entry("GET", "/", Route::Page, Access::Page),
    entry("GET", "/index.html", Route::Page, Access::Page),
    entry("GET", "/app.js", Route::App, Access::Page),
    entry("GET", "/style.css", Route::Style, Access::Page),
    entry("GET", "/api/state", Route::State, Access::Watch),
    entry("GET", "/api/scene", Route::Scene, Access::Watch),
    entry("GET", "/api/events", Route::Events, Access::Watch),
    entry("GET", "/api/frame.jpg", Route::Frame, Access::Watch),
    entry("GET", "/api/stream", Route::Stream, Access::Watch),
    entry("GET", "/api/detections", Route::Detections, Access::Watch),
    entry("GET", "/api/mask.png", Route::Mask, Access::Watch),
    entry("GET", "/api/vision", Route::Vision, Access::Watch),
    entry("PUT", "/api/vision", Route::SetVision, Access::Control),
    entry("POST", "/api/control", Route::TakeControl, Access::Take),
    entry(
        "POST",
        "/api/control/release",
        Route::ReleaseControl,
        Access::Control,
    ),
    entry("POST", "/api/control/ack", Route::Ack, Access::Control),
    entry("POST", "/api/stop", Route::Stop, Access::Stop),
    entry("POST", "/api/jog", Route::Jog, Access::Control),
    entry("POST", "/api/move", Route::Move, Access::Control),
    entry("POST", "/api/gripper", Route::Gripper, Access::Control),
    entry("POST", "/api/teach", Route::Teach, Access::Control),
    entry("POST", "/api/sort/start", Route::SortStart, Access::Control),
    entry("POST", "/api/sort/stop", Route::SortStop, Access::Stop),
    entry("POST", "/api/reconnect", Route::Reconnect, Access::Control),
    entry("POST", "/api/balls", Route::Balls, Access::Control),
    entry("GET", "/api/corners", Route::Corners, Access::Watch),
    entry("GET", "/api/board", Route::Board, Access::Watch),
    entry("POST", "/api/board/touch", Route::BoardTouch, Access::Control),
    entry("POST", "/api/board/fit", Route::BoardFit, Access::Control),
    entry("POST", "/api/board/camera", Route::BoardByCamera, Access::Control),
    entry("POST", "/api/board/clear", Route::BoardClear, Access::Control),
    entry("GET", "/api/calibration", Route::Calibration, Access::Watch),
    entry(
        "POST",
        "/api/calibration/capture",
        Route::CalibrationCapture,
        Access::Control,
    ),
    entry(
        "POST",
        "/api/calibration/solve",
        Route::CalibrationSolve,
        Access::Control,
    ),
    entry(
        "POST",
        "/api/calibration/extrinsics",
        Route::CalibrationExtrinsics,
        Access::Control,
    ),
    entry(
        "POST",
        "/api/calibration/clear",
        Route::CalibrationClear,
        Access::Control,
    ),
    entry("GET", "/api/plots/*", Route::Plot, Access::Watch),
];

impl Entry {
    fn matches(&self, path: &str) -> bool {
        match self.path.strip_suffix('*') {
            Some(prefix) => path.len() > prefix.len() && path.starts_with(prefix),
            None => self.path == path,
        }
    }
}

/// The route of `method` at `path`: 404 when no route has the path, 405 when none has it for
/// this method.
pub(crate) fn find(method: &str, path: &str) -> Result<&'static Entry, ApiError> {
    let mut at_path = ROUTES.iter().filter(|e| e.matches(path)).peekable();
    if at_path.peek().is_none() {
        return Err(ApiError::NoSuchPath(path.to_owned()));
    }
    at_path
        .find(|e| e.method == method)
        .ok_or_else(|| ApiError::Method {
            method: method.to_owned(),
            path: path.to_owned(),
        })
}

/// Whether a request is one the server handles ahead of the others (a stop).
pub(crate) fn urgent(method: &str, path: &str) -> bool {
    find(method, path).is_ok_and(|e| e.access == Access::Stop)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_request_finds_its_one_route_or_the_status_that_says_why_not() {
        assert_eq!(find("GET", "/api/state").unwrap().route, Route::State);
        assert_eq!(find("GET", "/api/plots/joints.png").unwrap().route, Route::Plot);
        assert!(matches!(find("GET", "/api/plots/"), Err(ApiError::NoSuchPath(_))));
        assert!(matches!(
            find("DELETE", "/api/state"),
            Err(ApiError::Method { .. })
        ));
        assert!(matches!(find("GET", "/api/jog"), Err(ApiError::Method { .. })));
        assert!(matches!(
            find("GET", "/api/nothing"),
            Err(ApiError::NoSuchPath(_))
        ));
        assert!(urgent("POST", "/api/stop") && urgent("POST", "/api/sort/stop"));
        assert!(!urgent("POST", "/api/jog") && !urgent("GET", "/api/stop"));
        for (i, a) in ROUTES.iter().enumerate() {
            for b in &ROUTES[i + 1..] {
                assert!(
                    a.method != b.method || a.path != b.path,
                    "{} {} twice",
                    a.method,
                    a.path
                );
            }
        }
    }

    /// Every route has its section (`### METHOD PATH`) in docs/CONSOLE_API.md, and every
    /// section there is a route: the documentation cannot leave one out or keep a dead one.
    #[test]
    fn the_documentation_has_every_route_and_no_other() {
        let doc = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/CONSOLE_API.md"));
        let documented: Vec<(String, String)> = doc
            .lines()
            .filter_map(|l| l.strip_prefix("### "))
            .filter_map(|h| {
                let h = h.trim_matches('`');
                let (m, p) = h.split_once(' ')?;
                Some((m.to_owned(), p.trim_matches('`').replace("NAME", "*")))
            })
            .collect();
        for e in ROUTES.iter().filter(|e| e.access != Access::Page) {
            assert!(
                documented.iter().any(|(m, p)| m == e.method && p == e.path),
                "{} {} is not documented",
                e.method,
                e.path
            );
        }
        for (m, p) in &documented {
            assert!(
                ROUTES.iter().any(|e| e.method == m && e.path == p),
                "the documentation has `{m} {p}`, which is no route"
            );
        }
    }
}
