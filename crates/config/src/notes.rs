//! What each key of `hephaestus.toml` means, in its units: the comments `hephaestus config`
//! writes, so a file made from it explains itself. A test holds every key the configuration
//! serialises to a note here.

use toml_edit::{DocumentMut, Item, Table};

/// (key path, note). Paths leave out array indices: `arm.joints.min_deg` is every joint's.
pub const NOTES: &[(&str, &str)] = &[
    (
        "arm",
        "The arm: its DH chain, limits and actuators. Lengths mm, angles degrees.",
    ),
    (
        "arm.homing_pose_deg",
        "The firmware's calibration (homing) pose: joint angles, base to elbow.",
    ),
    (
        "arm.min_tool_z_mm",
        "The lowest the tool point may go (robot frame z, mm): the table's surface. Every move, jog and taught pose keeps to it.",
    ),
    (
        "arm.base",
        "The fixed transform from the robot's base frame to the first joint's, as a DH row.",
    ),
    ("arm.base.d_mm", "DH offset along the previous z (mm)."),
    (
        "arm.base.theta_deg",
        "DH rotation about the previous z (degrees).",
    ),
    ("arm.base.a_mm", "DH length along the new x (mm)."),
    ("arm.base.alpha_deg", "DH twist about the new x (degrees)."),
    ("arm.joints", "One table per joint, base yaw, shoulder, elbow."),
    ("arm.joints.name", "The joint's name, used in messages."),
    ("arm.joints.min_deg", "Lower joint limit (degrees)."),
    ("arm.joints.max_deg", "Upper joint limit (degrees)."),
    (
        "arm.joints.max_velocity_deg_s",
        "The largest joint speed a planned move may use (degrees/s).",
    ),
    (
        "arm.joints.max_acceleration_deg_s2",
        "The largest joint acceleration a planned move may use (degrees/s²).",
    ),
    (
        "arm.joints.offset_deg",
        "Actuator angle = direction · q + offset_deg: the re-homing correction (`hephaestus arm calibrate-offsets`).",
    ),
    (
        "arm.joints.direction",
        "\"normal\", or \"reversed\" when the actuator turns against the joint.",
    ),
    (
        "arm.joints.dh",
        "The joint's DH row; its θ is added to the joint angle q.",
    ),
    ("arm.joints.dh.d_mm", "DH offset along the previous z (mm)."),
    (
        "arm.joints.dh.theta_deg",
        "DH rotation about the previous z, added to q (degrees).",
    ),
    ("arm.joints.dh.a_mm", "DH length along the new x (mm)."),
    ("arm.joints.dh.alpha_deg", "DH twist about the new x (degrees)."),
    (
        "vision",
        "Finding the balls: colour classes, white balance and the shape filter.",
    ),
    (
        "vision.white_balance",
        "Where the white point comes from: \"board\" (the board's white squares), \"gray-world\" or \"off\".",
    ),
    (
        "vision.classes",
        "One table per ball colour; hue bands may not overlap.",
    ),
    (
        "vision.classes.name",
        "The colour this class finds: a bin of [[sorter.bins]] takes it.",
    ),
    (
        "vision.classes.hue_deg",
        "Hue band [from, to] in degrees, counter-clockwise; from > to wraps through 0°.",
    ),
    (
        "vision.classes.min_saturation",
        "The least saturation (0–1) a pixel of the class needs.",
    ),
    (
        "vision.classes.min_value",
        "The least value (brightness, 0–1) a pixel of the class needs.",
    ),
    (
        "vision.classes.target",
        "false: a colour recognised only to be rejected (a pink ball is not a red one); no bin may take it. Absent: a ball to sort.",
    ),
    ("vision.filter", "Which regions count as balls."),
    (
        "vision.filter.radius_px",
        "The radius range [least, most] of one ball (pixels) in a frame reference_width_px wide; scaled up with a wider frame's width.",
    ),
    (
        "vision.filter.reference_width_px",
        "The frame width the pixel figures (radius_px, noise_area_px) are given at: 800 for the course's 800×600 frames.",
    ),
    (
        "vision.filter.min_circularity",
        "4πA/P² at least this (1 for a perfect disc).",
    ),
    (
        "vision.filter.max_aspect_ratio",
        "Major/minor axis ratio at most this.",
    ),
    (
        "vision.filter.min_fill_ratio",
        "Area / bounding-box area at least this (π/4 ≈ 0.785 for a disc).",
    ),
    (
        "vision.filter.noise_area_px",
        "Regions smaller than this (pixels, at reference_width_px) are noise, dropped without a report.",
    ),
    (
        "vision.filter.roi",
        "A polygon of pixel vertices a ball's centre must lie inside; empty is the whole frame.",
    ),
    (
        "vision.filter.split_touching",
        "Split regions that look like several touching balls.",
    ),
    (
        "link",
        "Talking to the arm: retries, what a stop does, and the LX-224 servo bus.",
    ),
    (
        "link.timeout_ms",
        "How long one attempt waits for an answer (ms).",
    ),
    (
        "link.attempts",
        "Attempts per exchange before the fault is reported.",
    ),
    (
        "link.on_stop",
        "After a stop has held the arm: \"hold\" keeps the torque on, \"release\" lets it be moved by hand (LX-224 bus only).",
    ),
    (
        "link.lx224",
        "One table per joint's servo on the LX-224 bus (`--link lx224:/dev/ttyUSB0`).",
    ),
    ("link.lx224.id", "The servo's bus id."),
    (
        "link.lx224.zero_ticks",
        "Servo ticks at joint angle 0 (0–1000 span 0–240°).",
    ),
    ("link.lx224.reversed", "The servo turns against the joint."),
    ("link.lx224_gripper", "A gripper driven by a bus servo."),
    ("link.lx224_gripper.id", "The gripper servo's bus id."),
    ("link.lx224_gripper.open_ticks", "Ticks with the jaws fully open."),
    ("link.lx224_gripper.closed_ticks", "Ticks with the jaws closed."),
    (
        "workspace",
        "The workspace: the board's squares, the balls' size and where the board lies.",
    ),
    ("workspace.square_mm", "The checkerboard's square size (mm)."),
    (
        "workspace.ball_radius_mm",
        "A ball's radius (mm): the height of its centre above the board.",
    ),
    (
        "workspace.board_to_robot",
        "Board frame to robot frame (`hephaestus calibrate board-to-robot`).",
    ),
    (
        "workspace.board_to_robot.matrix",
        "Row-major 4×4 homogeneous matrix, millimetres.",
    ),
    ("sorter", "The sort: home, bins and the state machine's patience."),
    (
        "sorter.home_mm",
        "The home position of the tool (robot frame, mm).",
    ),
    (
        "sorter.look_deg",
        "Joint angles the arm takes to look: folded aside, out of the camera's view (degrees).",
    ),
    (
        "sorter.approach_mm",
        "Approach and lift this far above a ball's centre (mm).",
    ),
    (
        "sorter.confirm_s",
        "Wait this long before confirming a sighting (s).",
    ),
    (
        "sorter.match_mm",
        "The same ball on a second look is within this (mm).",
    ),
    (
        "sorter.max_attempts",
        "Grasp attempts per ball before it is skipped.",
    ),
    (
        "sorter.empty_looks",
        "Consecutive empty looks before the sort is declared done.",
    ),
    (
        "sorter.timeout_s",
        "The longest the whole sort may take, in arm time (s).",
    ),
    (
        "sorter.sequence",
        "\"direct\" (home only where the path would dip over the table), or \"paper\" (home between pick and drop).",
    ),
    (
        "sorter.gripper_s",
        "How long the gripper takes to close or open (s): waited after each grasp and drop.",
    ),
    (
        "sorter.bins",
        "One table per bin (`hephaestus teach bin COLOUR`).",
    ),
    (
        "sorter.bins.color",
        "The colour of the balls it takes: a [[vision.classes]] name.",
    ),
    (
        "sorter.bins.drop_mm",
        "Where the tool lets go over the bin (robot frame, mm).",
    ),
    (
        "webcam",
        "The V4L2 webcam's controls, set each time it is opened (`hephaestus camera controls` lists the keys).",
    ),
    (
        "webcam.controls",
        "Key = value, e.g. { exposure_auto = 1, exposure_absolute = 150 }: stop clipping at the source. Automatic modes are set first.",
    ),
];

/// The note for a key path, if there is one.
pub fn note(path: &str) -> Option<&'static str> {
    NOTES.iter().find(|(p, _)| *p == path).map(|(_, n)| *n)
}

/// `text` (TOML) with each section and key preceded by its note; an array of tables gets its
/// notes on its first entry only. Values and their order are untouched.
pub fn commented(text: &str) -> Result<String, toml_edit::TomlError> {
    let mut doc: DocumentMut = text.parse()?;
    annotate(doc.as_table_mut(), "");
    let mut out = String::from(
        "# Hephaestus configuration: the sections left out take the built-in (real arm) values.\n",
    );
    out.push_str(&doc.to_string());
    Ok(out)
}

fn annotate(table: &mut Table, prefix: &str) {
    let keys: Vec<String> = table.iter().map(|(k, _)| k.to_owned()).collect();
    for key in keys {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let lines = note(&path).map(comment_lines);
        let Some(item) = table.get_mut(&key) else { continue };
        match item {
            Item::Table(sub) => {
                if let Some(lines) = &lines {
                    sub.decor_mut().set_prefix(format!("\n{lines}"));
                }
                annotate(sub, &path);
            }
            Item::ArrayOfTables(array) => {
                if let Some(first) = array.get_mut(0) {
                    if let Some(lines) = &lines {
                        first.decor_mut().set_prefix(format!("\n{lines}"));
                    }
                    annotate(first, &path);
                }
            }
            _ => {
                if let (Some(lines), Some(mut key)) = (lines, table.key_mut(&key)) {
                    key.leaf_decor_mut().set_prefix(lines);
                }
            }
        }
    }
}

fn comment_lines(note: &str) -> String {
    textwrap(note, 96).iter().map(|l| format!("# {l}\n")).collect()
}

/// Words into lines of at most `width` characters (a long word keeps its own line).
fn textwrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let line = lines.last_mut().expect("one line at least");
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(word.to_owned());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;

    /// Every key path of a TOML table, indices left out.
    fn paths(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (key, value) in table {
            let path = if prefix.is_empty() {
                key.clone()
            } else {
                format!("{prefix}.{key}")
            };
            match value {
                toml::Value::Table(t) => paths(t, &path, out),
                toml::Value::Array(a) if a.iter().all(toml::Value::is_table) && !a.is_empty() => {
                    for t in a.iter().filter_map(toml::Value::as_table) {
                        paths(t, &path, out);
                    }
                }
                _ => {}
            }
            out.push(path);
        }
    }

    #[test]
    fn every_key_the_configuration_writes_has_a_note() {
        let mut config = Config::default();
        config.link.lx224_gripper = Some(hephaestus_link::Lx224GripperConfig {
            id: 4,
            open_ticks: 300.0,
            closed_ticks: 700.0,
        });
        let table: toml::Table = toml::from_str(&config.to_toml_string()).unwrap();
        let mut all = Vec::new();
        paths(&table, "", &mut all);
        let missing: Vec<_> = all.iter().filter(|p| note(p).is_none()).collect();
        assert!(missing.is_empty(), "keys without a note: {missing:?}");
    }

    #[test]
    fn the_commented_file_reads_back_as_the_same_configuration() {
        let config = Config::default();
        let text = commented(&config.to_toml_string()).unwrap();
        assert!(
            text.contains("# Lower joint limit (degrees).\nmin_deg = -90.0"),
            "{text}"
        );
        assert!(
            text.contains("# The checkerboard's square size (mm).\nsquare_mm"),
            "{text}"
        );
        // The notes of the joints come once, on the first.
        assert_eq!(text.matches("# Lower joint limit").count(), 1);
        assert_eq!(Config::from_toml_str(&text).unwrap(), config);
    }

    #[test]
    fn notes_wrap_at_the_width() {
        let lines = textwrap("aaa bbb ccc", 7);
        assert_eq!(lines, ["aaa bbb", "ccc"]);
    }
}
