//! `plot traj` and `urdf` from the command line.

mod common;

use common::run;

use serde_json::Value;

#[test]
fn plot_traj_writes_pictures_and_the_data_they_draw() {
    let dir = common::scratch("plot-traj");
    let traj = [
        "--from",
        "0",
        "10",
        "-20",
        "--to",
        "45",
        "30",
        "15",
        "--kind",
        "cubic",
        "--duration",
        "2",
    ];
    let mut args = vec!["plot", "traj"];
    args.extend(traj);
    args.extend(["--out", dir.to_str().unwrap(), "--json"]);
    let out = run(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["duration_s"], 2.0);
    for (name, size) in [("joints.png", (1200, 1050)), ("tool.png", (1200, 620))] {
        let img = image::open(dir.join(name)).unwrap();
        assert_eq!((img.width(), img.height()), size, "{name}");
        assert!(std::fs::metadata(dir.join(name)).unwrap().len() > 10_000);
    }
    // The plotted data are the trajectory `traj` samples at the same times.
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(10).map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 200);
    let mut args = vec!["traj"];
    args.extend(traj);
    args.extend(["--samples", "200", "--json"]);
    let sampled: Value = serde_json::from_slice(&run(&args).stdout).unwrap();
    let (t, q) = (
        sampled["t"].as_array().unwrap(),
        sampled["q_deg"].as_array().unwrap(),
    );
    assert_eq!(t.len(), 200);
    for ((row, t), q) in rows.iter().zip(t).zip(q) {
        assert!((row[0] - t.as_f64().unwrap()).abs() < 1e-6);
        for j in 0..3 {
            assert!((row[1 + j] - q[j].as_f64().unwrap()).abs() < 1e-5, "{row:?} {q}");
        }
    }
    // Ends at rest: the last row's velocity is zero, its position the goal.
    let last = rows.last().unwrap();
    assert!((last[1] - 45.0).abs() < 1e-6 && last[4].abs() < 1e-6);
}

#[test]
fn plot_traj_refuses_what_traj_refuses() {
    let out = run(&[
        "plot",
        "traj",
        "--from",
        "0",
        "0",
        "0",
        "--to",
        "400",
        "0",
        "0",
        "--out",
        "/tmp/never",
    ]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(&["plot", "traj", "--from", "0", "0", "0", "--to", "10", "0", "0"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn urdf_parses_and_holds_the_configured_limits() {
    let out = run(&["urdf"]);
    assert!(out.status.success());
    let robot = urdf_rs::read_from_string(std::str::from_utf8(&out.stdout).unwrap()).unwrap();
    let config: Value = {
        let text = String::from_utf8(run(&["config"]).stdout).unwrap();
        let t: toml::Value = toml::from_str(&text).unwrap();
        serde_json::to_value(t).unwrap()
    };
    let joints = config["arm"]["joints"].as_array().unwrap();
    let revolute: Vec<&urdf_rs::Joint> = robot
        .joints
        .iter()
        .filter(|j| j.joint_type == urdf_rs::JointType::Revolute)
        .collect();
    assert_eq!(revolute.len(), joints.len());
    for (j, c) in revolute.iter().zip(joints) {
        assert_eq!(j.name, c["name"].as_str().unwrap());
        assert!((j.limit.lower.to_degrees() - c["min_deg"].as_f64().unwrap()).abs() < 1e-6);
        assert!((j.limit.upper.to_degrees() - c["max_deg"].as_f64().unwrap()).abs() < 1e-6);
    }
    let scratch = common::scratch("urdf");
    let file = scratch.join("hephaestus.urdf");
    assert!(run(&["urdf", "--out", file.to_str().unwrap()]).status.success());
    assert_eq!(std::fs::read(&file).unwrap(), out.stdout);
    let _ = std::fs::remove_file(&file);
}
