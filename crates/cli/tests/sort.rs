//! The main job from the command line: `sort` in simulation, and `sim-eval`.

use std::process::Command;

use serde_json::Value;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hephaestus"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn sort_in_simulation_puts_every_ball_in_its_bin() {
    let out = run(&["sort", "--seed", "3", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["seed"], 3);
    assert_eq!(v["total"], 4);
    assert_eq!(v["sorted"], 4);
    for b in v["balls"].as_array().unwrap() {
        assert_eq!(b["sorted"], true);
        assert_eq!(b["bin"], b["color"]);
        assert!(b["error"].is_null());
        assert_eq!(b["start_mm"].as_array().unwrap().len(), 2);
    }
    assert!(v["sim_time_s"].as_f64().unwrap() > v["wall_time_s"].as_f64().unwrap());
}

#[test]
fn sort_prints_a_line_per_ball() {
    let out = run(&[
        "sort",
        "--seed",
        "2",
        "--balls",
        "2",
        "--colors",
        "red,green",
        "--lighting",
        "dim",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("red     ball from") && text.contains("→ red bin"),
        "{text}"
    );
    assert!(text.contains("sorted 2/2"), "{text}");
}

#[test]
fn bad_sort_requests_exit_2() {
    assert_eq!(run(&["sort", "--colors", "blue"]).status.code(), Some(2));
    assert_eq!(run(&["sort", "--balls", "0"]).status.code(), Some(2));
    assert_eq!(run(&["sim-eval", "--scenes", "0"]).status.code(), Some(2));
}

#[test]
fn sim_eval_reports_its_success_rate() {
    let out = run(&[
        "sim-eval", "--scenes", "3", "--seed", "9", "--jobs", "2", "--json",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenes"], 3);
    assert!(v["success_rate"].as_f64().unwrap() >= 0.0);
    assert!(v["failures"].is_array());
    assert_eq!(out.status.success(), v["failures"].as_array().unwrap().is_empty());
}
