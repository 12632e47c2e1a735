//! The message types, as definitions: each field's name, base type and shape, from which come
//! the type's RIHS01 hash (REP-2016: the type description and every type it refers to, as
//! rosidl serialises them, SHA-256) and its `ros2msg` text (the `.msg` with every dependency
//! after a line of 80 `=`, as rosbag2 writes MCAP schemas). The ROS 2 Jazzy definitions (the
//! same in Kilted).

use std::collections::BTreeMap;
use std::fmt::Write;

use sha2::{Digest, Sha256};

/// A primitive type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prim {
    /// `bool`.
    Bool,
    /// `uint8`.
    U8,
    /// `int32`.
    I32,
    /// `uint32`.
    U32,
    /// `float32`.
    F32,
    /// `float64`.
    F64,
    /// `string` (unbounded).
    Str,
}

impl Prim {
    fn name(self) -> &'static str {
        match self {
            Prim::Bool => "bool",
            Prim::U8 => "uint8",
            Prim::I32 => "int32",
            Prim::U32 => "uint32",
            Prim::F32 => "float32",
            Prim::F64 => "float64",
            Prim::Str => "string",
        }
    }

    /// rosidl's type id.
    fn type_id(self) -> u32 {
        match self {
            Prim::U8 => 3,
            Prim::I32 => 6,
            Prim::U32 => 7,
            Prim::F32 => 10,
            Prim::F64 => 11,
            Prim::Bool => 15,
            Prim::Str => 17,
        }
    }
}

/// A field's base type: a primitive, or another message by its full name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    /// A primitive.
    Prim(Prim),
    /// A message type (`std_msgs/msg/Header`).
    Msg(&'static str),
}

/// A field's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// One value.
    One,
    /// A fixed array of this many.
    Array(u32),
    /// An unbounded sequence.
    Seq,
}

/// One field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Its name.
    pub name: &'static str,
    /// Its base type.
    pub base: Base,
    /// Its shape.
    pub shape: Shape,
}

/// One message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Def {
    /// Its full name, `pkg/msg/Name`.
    pub name: &'static str,
    /// Its fields, in order.
    pub fields: &'static [Field],
}

const fn f(name: &'static str, p: Prim) -> Field {
    Field {
        name,
        base: Base::Prim(p),
        shape: Shape::One,
    }
}

const fn seq(name: &'static str, p: Prim) -> Field {
    Field {
        name,
        base: Base::Prim(p),
        shape: Shape::Seq,
    }
}

const fn arr(name: &'static str, p: Prim, n: u32) -> Field {
    Field {
        name,
        base: Base::Prim(p),
        shape: Shape::Array(n),
    }
}

const fn m(name: &'static str, t: &'static str) -> Field {
    Field {
        name,
        base: Base::Msg(t),
        shape: Shape::One,
    }
}

const fn mseq(name: &'static str, t: &'static str) -> Field {
    Field {
        name,
        base: Base::Msg(t),
        shape: Shape::Seq,
    }
}

use Prim::{Bool, F32, F64, I32, Str, U8, U32};

/// Every type the bench speaks or refers to.
pub const DEFS: &[Def] = &[
    Def {
        name: "builtin_interfaces/msg/Time",
        fields: &[f("sec", I32), f("nanosec", U32)],
    },
    Def {
        name: "builtin_interfaces/msg/Duration",
        fields: &[f("sec", I32), f("nanosec", U32)],
    },
    Def {
        name: "std_msgs/msg/Header",
        fields: &[m("stamp", "builtin_interfaces/msg/Time"), f("frame_id", Str)],
    },
    Def {
        name: "std_msgs/msg/String",
        fields: &[f("data", Str)],
    },
    Def {
        name: "std_msgs/msg/Empty",
        fields: &[],
    },
    Def {
        name: "std_msgs/msg/ColorRGBA",
        fields: &[f("r", F32), f("g", F32), f("b", F32), f("a", F32)],
    },
    Def {
        name: "geometry_msgs/msg/Vector3",
        fields: &[f("x", F64), f("y", F64), f("z", F64)],
    },
    Def {
        name: "geometry_msgs/msg/Point",
        fields: &[f("x", F64), f("y", F64), f("z", F64)],
    },
    Def {
        name: "geometry_msgs/msg/Quaternion",
        fields: &[f("x", F64), f("y", F64), f("z", F64), f("w", F64)],
    },
    Def {
        name: "geometry_msgs/msg/Pose",
        fields: &[
            m("position", "geometry_msgs/msg/Point"),
            m("orientation", "geometry_msgs/msg/Quaternion"),
        ],
    },
    Def {
        name: "geometry_msgs/msg/Transform",
        fields: &[
            m("translation", "geometry_msgs/msg/Vector3"),
            m("rotation", "geometry_msgs/msg/Quaternion"),
        ],
    },
    Def {
        name: "geometry_msgs/msg/TransformStamped",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            f("child_frame_id", Str),
            m("transform", "geometry_msgs/msg/Transform"),
        ],
    },
    Def {
        name: "tf2_msgs/msg/TFMessage",
        fields: &[mseq("transforms", "geometry_msgs/msg/TransformStamped")],
    },
    Def {
        name: "sensor_msgs/msg/JointState",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            seq("name", Str),
            seq("position", F64),
            seq("velocity", F64),
            seq("effort", F64),
        ],
    },
    Def {
        name: "sensor_msgs/msg/CompressedImage",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            f("format", Str),
            seq("data", U8),
        ],
    },
    Def {
        name: "sensor_msgs/msg/RegionOfInterest",
        fields: &[
            f("x_offset", U32),
            f("y_offset", U32),
            f("height", U32),
            f("width", U32),
            f("do_rectify", Bool),
        ],
    },
    Def {
        name: "sensor_msgs/msg/CameraInfo",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            f("height", U32),
            f("width", U32),
            f("distortion_model", Str),
            seq("d", F64),
            arr("k", F64, 9),
            arr("r", F64, 9),
            arr("p", F64, 12),
            f("binning_x", U32),
            f("binning_y", U32),
            m("roi", "sensor_msgs/msg/RegionOfInterest"),
        ],
    },
    Def {
        name: "visualization_msgs/msg/UVCoordinate",
        fields: &[f("u", F32), f("v", F32)],
    },
    Def {
        name: "visualization_msgs/msg/MeshFile",
        fields: &[f("filename", Str), seq("data", U8)],
    },
    Def {
        name: "visualization_msgs/msg/Marker",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            f("ns", Str),
            f("id", I32),
            f("type", I32),
            f("action", I32),
            m("pose", "geometry_msgs/msg/Pose"),
            m("scale", "geometry_msgs/msg/Vector3"),
            m("color", "std_msgs/msg/ColorRGBA"),
            m("lifetime", "builtin_interfaces/msg/Duration"),
            f("frame_locked", Bool),
            mseq("points", "geometry_msgs/msg/Point"),
            mseq("colors", "std_msgs/msg/ColorRGBA"),
            f("texture_resource", Str),
            m("texture", "sensor_msgs/msg/CompressedImage"),
            mseq("uv_coordinates", "visualization_msgs/msg/UVCoordinate"),
            f("text", Str),
            f("mesh_resource", Str),
            m("mesh_file", "visualization_msgs/msg/MeshFile"),
            f("mesh_use_embedded_materials", Bool),
        ],
    },
    Def {
        name: "visualization_msgs/msg/MarkerArray",
        fields: &[mseq("markers", "visualization_msgs/msg/Marker")],
    },
    Def {
        name: "trajectory_msgs/msg/JointTrajectoryPoint",
        fields: &[
            seq("positions", F64),
            seq("velocities", F64),
            seq("accelerations", F64),
            seq("effort", F64),
            m("time_from_start", "builtin_interfaces/msg/Duration"),
        ],
    },
    Def {
        name: "trajectory_msgs/msg/JointTrajectory",
        fields: &[
            m("header", "std_msgs/msg/Header"),
            seq("joint_names", Str),
            mseq("points", "trajectory_msgs/msg/JointTrajectoryPoint"),
        ],
    },
];

/// The definition of `name`, if it is one of [`DEFS`].
pub fn def(name: &str) -> Option<&'static Def> {
    DEFS.iter().find(|d| d.name == name)
}

fn def_of(name: &str) -> &'static Def {
    // Every nested name in the table is a name in the table (a unit test walks them all).
    def(name).unwrap_or_else(|| panic!("{name} is referred to but not defined"))
}

/// `name` and every type it refers to, transitively, by name.
fn closure(name: &'static str, into: &mut BTreeMap<&'static str, &'static Def>) {
    let d = def_of(name);
    if into.insert(name, d).is_none() {
        for field in d.fields {
            if let Base::Msg(t) = field.base {
                closure(t, into);
            }
        }
    }
}

/// A JSON string as Python's `json.dumps` writes it (ASCII, escaped).
fn json_str(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
        }
    }
    out.push('"');
}

/// One type's description, as rosidl writes it for the hash.
fn description(d: &Def, out: &mut String) {
    out.push_str("{\"type_name\": ");
    json_str(d.name, out);
    out.push_str(", \"fields\": [");
    let empty = [f("structure_needs_at_least_one_member", U8)];
    let fields = if d.fields.is_empty() { &empty[..] } else { d.fields };
    for (i, field) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        let (base, nested) = match field.base {
            Base::Prim(p) => (p.type_id(), ""),
            Base::Msg(t) => (1, t),
        };
        let (extra, capacity) = match field.shape {
            Shape::One => (0, 0),
            Shape::Array(n) => (48, n),
            Shape::Seq => (144, 0),
        };
        out.push_str("{\"name\": ");
        json_str(field.name, out);
        let _ = write!(
            out,
            ", \"type\": {{\"type_id\": {}, \"capacity\": {capacity}, \"string_capacity\": 0, \"nested_type_name\": ",
            base + extra
        );
        json_str(nested, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The RIHS01 hash of `name` (`RIHS01_` and 64 hex digits).
pub fn rihs01(name: &'static str) -> String {
    let mut refs = BTreeMap::new();
    closure(name, &mut refs);
    let mut json = String::from("{\"type_description\": ");
    description(def_of(name), &mut json);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (i, d) in refs.values().filter(|d| d.name != name).enumerate() {
        if i > 0 {
            json.push_str(", ");
        }
        description(d, &mut json);
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let mut hex = String::with_capacity(7 + 64);
    hex.push_str("RIHS01_");
    for b in digest {
        let _ = write!(hex, "{b:02x}");
    }
    hex
}

fn msg_lines(d: &Def, out: &mut String) {
    for field in d.fields {
        // A field names its type as a `.msg` file does, `pkg/Name`; the sections below
        // name theirs `pkg/msg/Name`.
        let short;
        let base = match field.base {
            Base::Prim(p) => p.name(),
            Base::Msg(t) => {
                short = t.replacen("/msg/", "/", 1);
                &short
            }
        };
        let shape = match field.shape {
            Shape::One => String::new(),
            Shape::Array(n) => format!("[{n}]"),
            Shape::Seq => "[]".into(),
        };
        let _ = writeln!(out, "{base}{shape} {}", field.name);
    }
}

/// `name`'s `ros2msg` text: its fields (nested types named `pkg/Type`, as in a `.msg` file),
/// then each type it refers to after a line of 80 `=` and `MSG: pkg/msg/Type` (the form
/// Jazzy's rosbag2 writes; mcap-ros2-support and rosbags read both).
pub fn msgdef(name: &'static str) -> String {
    let mut refs = BTreeMap::new();
    closure(name, &mut refs);
    let mut out = String::new();
    msg_lines(def_of(name), &mut out);
    for d in refs.values().filter(|d| d.name != name) {
        out.push_str(&"=".repeat(80));
        out.push('\n');
        let _ = writeln!(out, "MSG: {}", d.name);
        msg_lines(d, &mut out);
    }
    out
}

/// `pkg::msg::dds_::Name_`, as rmw_zenoh names the type in its keys.
pub fn dds_name(name: &str) -> String {
    let mut parts = name.splitn(3, '/');
    let (pkg, kind, short) = (
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
        parts.next().unwrap_or(""),
    );
    format!("{pkg}::{kind}::dds_::{short}_")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hashes ROS 2 Jazzy (and Kilted) give these types, as rosbags computes them.
    const KNOWN: [(&str, &str); 8] = [
        (
            "sensor_msgs/msg/JointState",
            "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
        ),
        (
            "tf2_msgs/msg/TFMessage",
            "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
        ),
        (
            "sensor_msgs/msg/CompressedImage",
            "RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a",
        ),
        (
            "sensor_msgs/msg/CameraInfo",
            "RIHS01_b3dfd68ff46c9d56c80fd3bd4ed22c7a4ddce8c8348f2f59c299e73118e7e275",
        ),
        (
            "visualization_msgs/msg/MarkerArray",
            "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
        ),
        (
            "std_msgs/msg/String",
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
        ),
        (
            "std_msgs/msg/Empty",
            "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312",
        ),
        (
            "trajectory_msgs/msg/JointTrajectory",
            "RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e",
        ),
    ];

    #[test]
    fn every_hash_is_recomputed_from_the_definitions() {
        for (name, want) in KNOWN {
            let t = def(name).unwrap().name;
            assert_eq!(rihs01(t), want, "{name}");
        }
        assert_eq!(
            rihs01("std_msgs/msg/Header"),
            "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
        );
    }

    #[test]
    fn every_nested_type_is_defined() {
        for d in DEFS {
            for field in d.fields {
                if let Base::Msg(t) = field.base {
                    assert!(def(t).is_some(), "{}.{} refers to {t}", d.name, field.name);
                }
            }
        }
    }

    #[test]
    fn a_definition_text_lists_its_dependencies_by_their_full_names() {
        let text = msgdef("sensor_msgs/msg/JointState");
        assert!(
            text.starts_with("std_msgs/Header header\nstring[] name\n"),
            "{text}"
        );
        assert!(
            text.contains("\nMSG: std_msgs/msg/Header\nbuiltin_interfaces/Time stamp\n"),
            "{text}"
        );
        assert!(
            text.contains("MSG: builtin_interfaces/msg/Time\nint32 sec\nuint32 nanosec\n"),
            "{text}"
        );
        assert_eq!(text.matches(&"=".repeat(80)).count(), 2);
        assert_eq!(
            dds_name("sensor_msgs/msg/JointState"),
            "sensor_msgs::msg::dds_::JointState_"
        );
    }
}
