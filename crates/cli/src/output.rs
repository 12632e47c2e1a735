//! How every command ends: one JSON document or human text on stdout, one error line on stderr,
//! and the exit status.
//!
//! Exit status: 0 success (or standard output closed by its reader, which ends a command
//! quietly), 1 an output could not be written (a full disk), 2 bad input, 3 a well-formed
//! request that cannot be met, or a job that finished with some part of it failed.

use std::fmt::Display;
use std::io::Write;
use std::process::ExitCode;

/// What a command produced: the JSON document and its human rendering.
pub struct Report {
    pub json: serde_json::Value,
    pub human: String,
}

impl Report {
    pub fn new(json: serde_json::Value, human: String) -> Self {
        Report { json, human }
    }

    /// A library's answer: its serde form as the JSON, its `Display` as the human text.
    pub fn of<T: serde::Serialize + Display>(answer: &T) -> CommandResult {
        let json = serde_json::to_value(answer).map_err(Failure::bad_input)?;
        Ok(Report::new(json, answer.to_string()))
    }

    /// A command that already printed its output (streaming, as `ik --batch` does).
    pub fn printed() -> Self {
        Report {
            json: serde_json::Value::Null,
            human: String::new(),
        }
    }
}

/// A command that failed, with the exit status it deserves.
pub enum Failure {
    /// Malformed input: exit 2.
    BadInput(String),
    /// A well-formed request that cannot be met (unreachable, outside the limits): exit 3.
    Unmet(String),
    /// Finished with some items failed: the report is printed, then `why` on stderr, and the
    /// command exits with `status`.
    Partial { report: Report, status: u8, why: String },
    /// A signal stopped the command (the arm holds where it was): exit 130, after the report of
    /// what was done when there is one.
    Interrupted { report: Option<Report>, why: String },
    /// Standard output was closed by its reader: stop, quietly.
    Closed,
    /// An output (standard output, a file) could not be written: exit 1.
    Output(String),
}

impl Failure {
    pub fn bad_input(e: impl Display) -> Self {
        Failure::BadInput(e.to_string())
    }

    pub fn unmet(e: impl Display) -> Self {
        Failure::Unmet(e.to_string())
    }
}

pub type CommandResult = Result<Report, Failure>;

/// Write `text` to standard output now; a closed pipe is [`Failure::Closed`], any other
/// failure (a full disk) one error.
pub fn print(text: &str) -> Result<(), Failure> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(stdout_failure)
}

/// The failure of a write to standard output.
pub fn stdout_failure(e: std::io::Error) -> Failure {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Failure::Closed
    } else {
        Failure::Output(format!("cannot write to standard output: {e}"))
    }
}

/// One line on standard error, for progress and warnings; a closed or full stderr is no
/// reason to stop.
pub fn note(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

fn print_report(report: &Report, json: bool) -> Result<(), Failure> {
    if json {
        if report.json.is_null() {
            return Ok(());
        }
        print(&format!("{}\n", report.json))
    } else if report.human.is_empty() {
        Ok(())
    } else if report.human.ends_with('\n') {
        print(&report.human)
    } else {
        print(&format!("{}\n", report.human))
    }
}

pub fn finish(outcome: CommandResult, json: bool) -> ExitCode {
    let error = |msg: &str, code: u8| {
        note(&format!("error: {}", one_line(msg)));
        ExitCode::from(code)
    };
    let printed = |report: &Report| match print_report(report, json) {
        Ok(()) => None,
        Err(Failure::Output(msg)) => Some(error(&msg, 1)),
        Err(_) => Some(ExitCode::SUCCESS),
    };
    match outcome {
        Ok(report) => printed(&report).unwrap_or(ExitCode::SUCCESS),
        Err(Failure::BadInput(msg)) => error(&msg, 2),
        Err(Failure::Unmet(msg)) => error(&msg, 3),
        Err(Failure::Partial { report, status, why }) => {
            printed(&report).unwrap_or_else(|| error(&why, status))
        }
        Err(Failure::Interrupted { report, why }) => {
            let status = hephaestus_bench::STOPPED_STATUS;
            match report {
                Some(report) => printed(&report).unwrap_or_else(|| error(&why, status)),
                None => error(&why, status),
            }
        }
        Err(Failure::Closed) => ExitCode::SUCCESS,
        Err(Failure::Output(msg)) => error(&msg, 1),
    }
}

fn one_line(msg: &str) -> String {
    msg.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `report` passed on, or, when a signal stopped the command, the failure that prints it and
/// exits 130.
pub fn unless_stopped(report: Report) -> Result<Report, Failure> {
    if hephaestus_bench::signalled() {
        Err(Failure::Interrupted {
            report: Some(report),
            why: hephaestus_arm::ArmError::Interrupted.to_string(),
        })
    } else {
        Ok(report)
    }
}
