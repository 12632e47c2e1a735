//! rmw_zenoh's names on the zenoh wire: a topic's data key, the liveliness tokens that make
//! `ros2 node list` and `ros2 topic list` see the bench, their QoS strings, and the attachment
//! every sample carries; and the checks a ROS name, namespace or domain must pass.

use crate::types::{dds_name, rihs01};

/// The bench's node.
pub const NODE: &str = "hephaestus";
/// The emulated world's node (`emulate --world`), which says what the world holds.
pub const WORLD_NODE: &str = "hephaestus_world";

/// The highest ROS domain id (`ROS_DOMAIN_ID`).
pub const MAX_DOMAIN: u32 = 232;

/// Why a ROS name, namespace or domain was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NameError {
    /// A namespace that is no ROS namespace.
    #[error("namespace `{0}`: {1}")]
    Namespace(String, &'static str),
    /// A domain past the last one.
    #[error("domain {0}: ROS domains are 0–{MAX_DOMAIN}")]
    Domain(u32),
    /// An endpoint that is none of zenoh's TCP ones.
    #[error("endpoint `{0}`: {1} (a zenoh router is tcp/HOST:PORT, e.g. tcp/192.168.1.20:7447)")]
    Endpoint(String, &'static str),
}

/// `ns` as a namespace: `/`-separated tokens of letters, digits and `_`, none starting with a
/// digit, none empty (a leading `/` is allowed, a trailing one dropped); the root (`/`, or
/// nothing) is no namespace to give. Returned without its outer slashes (`lab/bench3`).
pub fn namespace(ns: &str) -> Result<String, NameError> {
    let bad = |why| NameError::Namespace(ns.to_owned(), why);
    let trimmed = ns.strip_prefix('/').unwrap_or(ns);
    let trimmed = trimmed.strip_suffix('/').unwrap_or(trimmed);
    if trimmed.is_empty() {
        return Err(bad("the root is no namespace: leave it out"));
    }
    for token in trimmed.split('/') {
        if token.is_empty() {
            return Err(bad("two slashes in a row"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad("only letters, digits and _ between the slashes"));
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(bad("a part starts with a digit"));
        }
    }
    Ok(trimmed.to_owned())
}

/// `domain` if it is a ROS domain.
pub fn domain(domain: u32) -> Result<u32, NameError> {
    if domain > MAX_DOMAIN {
        Err(NameError::Domain(domain))
    } else {
        Ok(domain)
    }
}

/// `text` as a zenoh TCP endpoint: `tcp/HOST:PORT`, the port 1–65535, the host a name or an
/// address (IPv6 in brackets).
///
/// ```
/// use hephaestus_ros2::keys::endpoint;
/// assert_eq!(endpoint("tcp/192.168.1.20:7447").unwrap(), "tcp/192.168.1.20:7447");
/// assert!(endpoint("tcp/[::1]:7447").is_ok());
/// for bad in ["192.168.1.20:7447", "tcp/host", "tcp/:7447", "tcp/h:0", "tcp/h:99999", "udp/h:1", "tcp/a b:1"] {
///     assert!(endpoint(bad).is_err(), "{bad}");
/// }
/// ```
pub fn endpoint(text: &str) -> Result<String, NameError> {
    let bad = |why| NameError::Endpoint(text.to_owned(), why);
    let rest = text
        .strip_prefix("tcp/")
        .ok_or_else(|| bad("it must start with tcp/"))?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("it names no port"))?;
    let port: u16 = port.parse().map_err(|_| bad("its port is not 1–65535"))?;
    if port == 0 {
        return Err(bad("its port is not 1–65535"));
    }
    let host_ok = if let Some(v6) = host.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
        v6.parse::<std::net::Ipv6Addr>().is_ok()
    } else {
        !host.is_empty()
            && host
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '.' || c == '-')
    };
    if !host_ok {
        return Err(bad("its host is no name or address"));
    }
    Ok(text.to_owned())
}

/// The fully qualified topic: `/NS/topic` (`topic` given as `/joint_states` or `joint_states`).
pub fn qualified(ns: &str, topic: &str) -> String {
    let topic = topic.trim_start_matches('/');
    if ns.is_empty() {
        format!("/{topic}")
    } else {
        format!("/{ns}/{topic}")
    }
}

/// A topic's data key: `<domain>/<topic without its outer slashes>/<dds type>/<RIHS01>`.
///
/// ```
/// let key = hephaestus_ros2::keys::data_key(0, "/joint_states", "sensor_msgs/msg/JointState");
/// assert_eq!(key, "0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e");
/// ```
pub fn data_key(domain: u32, topic: &str, ty: &'static str) -> String {
    format!(
        "{domain}/{}/{}/{}",
        topic.trim_matches('/'),
        dds_name(ty),
        rihs01(ty)
    )
}

/// A name in a liveliness token: every `/` a `%`, none at all `%`.
fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// A topic's QoS, as the bench offers it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliable (or best effort).
    pub reliable: bool,
    /// Transient-local (or volatile).
    pub transient_local: bool,
    /// Keep the last this many.
    pub depth: u32,
}

impl Qos {
    /// Reliable, volatile, keep last `depth`.
    pub const fn reliable(depth: u32) -> Qos {
        Qos {
            reliable: true,
            transient_local: false,
            depth,
        }
    }

    /// Best effort, volatile, keep last `depth` (sensor data: a camera's images).
    pub const fn sensor(depth: u32) -> Qos {
        Qos {
            reliable: false,
            transient_local: false,
            depth,
        }
    }

    /// rmw_zenoh's `qos_to_keyexpr`: each field left empty where it is rmw_zenoh's default
    /// (reliable, volatile, keep last, depth 42, no deadline, lifespan or lease).
    ///
    /// ```
    /// use hephaestus_ros2::keys::Qos;
    /// assert_eq!(Qos::reliable(10).keyexpr(), "::,10:,:,:,,");
    /// assert_eq!(Qos::sensor(5).keyexpr(), "2::,5:,:,:,,");
    /// ```
    pub fn keyexpr(self) -> String {
        let reliability = if self.reliable { "" } else { "2" };
        let durability = if self.transient_local { "1" } else { "" };
        let depth = if self.depth == 42 {
            String::new()
        } else {
            self.depth.to_string()
        };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }

    /// As rosbag2 (Jazzy, metadata version 9) writes `offered_qos_profiles` into an MCAP
    /// channel: a YAML list of one profile, enums as words.
    pub fn yaml(self) -> String {
        const FOREVER: &str = "{sec: 9223372036, nsec: 854775807}";
        format!(
            "- history: keep_last\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline: {FOREVER}\n  lifespan: {FOREVER}\n  liveliness: automatic\n  liveliness_lease_duration: {FOREVER}\n  avoid_ros_namespace_conventions: false\n",
            self.depth,
            if self.reliable { "reliable" } else { "best_effort" },
            if self.transient_local {
                "transient_local"
            } else {
                "volatile"
            },
        )
    }
}

/// Who the tokens speak for: the zenoh session, the domain, the node's namespace and name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    /// The session's zenoh id (lowercase hex).
    pub zid: String,
    /// The ROS domain.
    pub domain: u32,
    /// The namespace, without its outer slashes (empty for none).
    pub namespace: String,
    /// The node's name (`hephaestus`).
    pub name: String,
    /// The node's entity id within the session.
    pub id: u64,
}

/// What an entity is, in its token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A publisher (`MP`).
    Publisher,
    /// A subscription (`MS`).
    Subscription,
}

impl Node {
    fn prefix(&self, entity: u64, kind: &str) -> String {
        // The namespace as ROS writes it (`/lab/bench3`, mangled `%lab%bench3`); none is `%`.
        let namespace = match self.namespace.as_str() {
            "" => String::new(),
            ns => format!("/{ns}"),
        };
        format!(
            "@ros2_lv/{}/{}/{}/{entity}/{kind}/%/{}/{}",
            self.domain,
            self.zid,
            self.id,
            mangle(&namespace),
            self.name
        )
    }

    /// The node's own token (`NN`): `ros2 node list` shows it.
    pub fn token(&self) -> String {
        self.prefix(self.id, "NN")
    }

    /// A publisher's or subscription's token, entity `entity` of the session, on `topic`
    /// (fully qualified) of type `ty` with `qos`.
    pub fn entity_token(&self, entity: u64, kind: Kind, topic: &str, ty: &'static str, qos: Qos) -> String {
        let kind = match kind {
            Kind::Publisher => "MP",
            Kind::Subscription => "MS",
        };
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(entity, kind),
            mangle(topic),
            dds_name(ty),
            rihs01(ty),
            qos.keyexpr()
        )
    }
}

/// The 33 bytes every sample carries (rmw_zenoh drops one without): its sequence number (from 1,
/// per publisher), its source time (ns since the UNIX epoch), and the publisher's GID, as
/// `i64 LE ‖ i64 LE ‖ 0x10 ‖ 16 bytes`.
///
/// ```
/// let a = hephaestus_ros2::keys::attachment(1, 2, &[7; 16]);
/// assert_eq!(a.len(), 33);
/// assert_eq!(&a[..9], &[1, 0, 0, 0, 0, 0, 0, 0, 2]);
/// assert_eq!(a[16], 0x10);
/// ```
pub fn attachment(sequence: i64, source_ns: i64, gid: &[u8; 16]) -> [u8; 33] {
    let mut a = [0u8; 33];
    a[..8].copy_from_slice(&sequence.to_le_bytes());
    a[8..16].copy_from_slice(&source_ns.to_le_bytes());
    a[16] = 0x10;
    a[17..].copy_from_slice(gid);
    a
}

/// A stable GID for an entity: the first 16 bytes of the SHA-256 of its token (any 16 stable
/// bytes deliver; these also tell every entity apart).
pub fn gid(token: &str) -> [u8; 16] {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(token.as_bytes());
    let mut g = [0u8; 16];
    g.copy_from_slice(&d[..16]);
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_are_checked_as_ros_names() {
        assert_eq!(namespace("/lab/bench_3").unwrap(), "lab/bench_3");
        assert_eq!(namespace("bench3/").unwrap(), "bench3");
        for bad in ["", "/", "//", "a//b", "a b", "../up", "..", "3rd", "a/.", "é"] {
            assert!(namespace(bad).is_err(), "{bad}");
        }
        assert!(domain(232).is_ok() && domain(233).is_err());
        assert_eq!(qualified("lab", "/joint_states"), "/lab/joint_states");
        assert_eq!(qualified("", "joint_states"), "/joint_states");
    }

    #[test]
    fn tokens_follow_rmw_zenohs_layout() {
        let node = Node {
            zid: "8b20917502ee955ac4476e0266340d5c".into(),
            domain: 2,
            namespace: String::new(),
            name: "talker".into(),
            id: 0,
        };
        assert_eq!(
            node.token(),
            "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/0/NN/%/%/talker"
        );
        // rmw_zenoh's design document's demo talker, but for its depth of 7.
        let mut qos = Qos::reliable(7);
        assert_eq!(
            node.entity_token(10, Kind::Publisher, "/chatter", "std_msgs/msg/String", qos),
            "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,"
        );
        qos.transient_local = true;
        qos.depth = 1;
        assert_eq!(qos.keyexpr(), ":1:,1:,:,:,,");
        assert_eq!(Qos::reliable(42).keyexpr(), "::,:,:,:,,");
        let namespaced = Node {
            namespace: "lab/bench3".into(),
            ..node
        };
        let t = namespaced.entity_token(
            3,
            Kind::Subscription,
            "/lab/bench3/hephaestus/stop",
            "std_msgs/msg/Empty",
            Qos::reliable(10),
        );
        assert!(
            t.contains("/MS/%/%lab%bench3/talker/%lab%bench3%hephaestus%stop/std_msgs::msg::dds_::Empty_/"),
            "{t}"
        );
        assert_eq!(t.split('/').count(), 13, "{t}");
    }
}
