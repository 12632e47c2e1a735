//! How every command ends: one JSON document or human text on stdout, one error line on stderr,
//! and the exit status.

use std::fmt::Display;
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

    /// A command that already printed its output (streaming, as `ik --batch` does).
    pub fn printed() -> Self {
        Report {
            json: serde_json::Value::Null,
            human: String::new(),
        }
    }
}

/// A command that failed, with the exit status it deserves.
#[derive(Debug)]
pub enum Failure {
    /// Malformed input: exit 2.
    BadInput(String),
    /// A well-formed request that cannot be met (unreachable, outside the limits): exit 3.
    Unmet(String),
    /// Finished and already printed, but with some items failed (exit with this status).
    Partial(u8),
}

impl Failure {
    pub fn bad_input(e: impl Display) -> Self {
        Failure::BadInput(e.to_string())
    }

    pub fn unmet(e: impl Display) -> Self {
        Failure::Unmet(e.to_string())
    }
}

pub type Outcome = Result<Report, Failure>;

pub fn finish(outcome: Outcome, json: bool) -> ExitCode {
    match outcome {
        Ok(report) => {
            if json {
                if !report.json.is_null() {
                    println!("{}", report.json);
                }
            } else if !report.human.is_empty() {
                print!("{}", report.human);
                if !report.human.ends_with('\n') {
                    println!();
                }
            }
            ExitCode::SUCCESS
        }
        Err(Failure::BadInput(msg)) => {
            eprintln!("error: {}", one_line(&msg));
            ExitCode::from(2)
        }
        Err(Failure::Unmet(msg)) => {
            eprintln!("error: {}", one_line(&msg));
            ExitCode::from(3)
        }
        Err(Failure::Partial(code)) => ExitCode::from(code),
    }
}

fn one_line(msg: &str) -> String {
    msg.split_whitespace().collect::<Vec<_>>().join(" ")
}
