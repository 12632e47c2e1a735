//! The real photos that live beside a checkout, not in it (`../shared/data/real`: the course's
//! calibration and workspace photos, other benches' frames with their truth), for the tests and
//! benchmarks that need them. A clone of the repository alone has none: each such test says so
//! in one line and is skipped (the line counts the skips so far), so a user's `cargo test`
//! passes; with `HEPHAESTUS_REAL_DATA=required` (CI sets it) a missing file fails the test
//! instead, so CI never passes a test that checked nothing.
//!
//! Owns finding that folder only; it must hold no test logic and be no normal dependency of any
//! crate.
//!
//! ```
//! // A test that needs the real workspace photo:
//! let Some(photo) = hephaestus_realdata::path("workspace/undistorted-balls-and-bins.png") else {
//!     return; // skipped, and said so
//! };
//! assert!(photo.is_file());
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The variable that, set to `required`, makes missing real data a failure.
pub const REQUIRED_VAR: &str = "HEPHAESTUS_REAL_DATA";

/// Tests skipped so far in this process for want of the real data.
static SKIPPED: AtomicUsize = AtomicUsize::new(0);

/// Where the real data is: `../shared/data/real` from the workspace's root.
pub fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data/real"))
}

/// The file or folder `relative` under the real data, if this checkout has it; otherwise the
/// skip said on stderr (past the test harness's capture, so it shows) and `None`, or a panic
/// when [`REQUIRED_VAR`] is `required`.
pub fn path(relative: &str) -> Option<PathBuf> {
    let p = root().join(relative);
    if p.exists() {
        return Some(p);
    }
    let shown = format!("../shared/data/real/{relative}");
    if std::env::var(REQUIRED_VAR).is_ok_and(|v| v == "required") {
        panic!("{shown} is absent, and {REQUIRED_VAR}=required: this run must check the real data");
    }
    let n = SKIPPED.fetch_add(1, Ordering::SeqCst) + 1;
    let _ = writeln!(
        std::io::stderr(),
        "skipped (real data {n}): needs {shown}, which a clone of the repository alone does not have"
    );
    None
}

/// How many tests this process skipped for want of the real data.
pub fn skipped() -> usize {
    SKIPPED.load(Ordering::SeqCst)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This test binary run on the child test alone, with the variable `required` or not.
    fn child(required: bool) -> std::process::Output {
        let me = std::env::current_exe().unwrap();
        let mut run = std::process::Command::new(me);
        run.args(["--exact", "tests::looks_for_a_missing_photo", "--include-ignored"])
            .env("HEPHAESTUS_REALDATA_CHILD", "1")
            .env_remove(REQUIRED_VAR);
        if required {
            run.env(REQUIRED_VAR, "required");
        }
        run.output().unwrap()
    }

    #[test]
    fn a_missing_file_is_skipped_and_counted_or_fails_when_required() {
        let skipped = child(false);
        let said = String::from_utf8_lossy(&skipped.stderr);
        assert!(skipped.status.success(), "{said}");
        assert!(
            said.contains("skipped (real data 1): needs ../shared/data/real/no/such/photo.png"),
            "{said}"
        );
        let required = child(true);
        assert!(
            !required.status.success(),
            "{}",
            String::from_utf8_lossy(&required.stdout)
        );
        assert!(String::from_utf8_lossy(&required.stdout).contains("must check the real data"));
    }

    #[test]
    #[ignore = "a child of a_missing_file_is_skipped_and_counted_or_fails_when_required"]
    fn looks_for_a_missing_photo() {
        if std::env::var_os("HEPHAESTUS_REALDATA_CHILD").is_some() {
            assert!(path("no/such/photo.png").is_none());
            assert_eq!(skipped(), 1);
        }
    }
}
