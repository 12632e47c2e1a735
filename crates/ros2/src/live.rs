//! The bench live on a ROS 2 network, in rmw_zenoh's format, without ROS on the bench: a zenoh
//! session in client mode to the ROS host's router (`rmw_zenohd`), the node `hephaestus` and
//! each publisher and subscription declared by their liveliness tokens (so `ros2 node list`,
//! `ros2 topic list` and `ros2 topic echo` see them), every sample on its exact data key with
//! its 33-byte attachment, and the commands it takes: `hephaestus/stop` (`std_msgs/Empty`,
//! always honoured, whatever its payload) and, when asked for, `hephaestus/joint_trajectory`.
//!
//! Samples go out on a thread of its own, handed over a bounded queue that drops when full:
//! the control loop never waits on the network, and a router that is slow or gone loses
//! samples, never ticks. A router absent or lost is said once, and said again when it is back.
//! Latched (`transient_local`) samples — the URDF — are kept and sent again every few seconds
//! and on every reconnection, so RViz started late still gets `/robot_description`.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::Duration;

use zenoh::Wait;
use zenoh::qos::CongestionControl;

use crate::keys::{self, Kind, Node, Qos, qualified};
use crate::msgs::{JointTrajectory, Message};
use crate::recorder::{Outlet, wall_clock_ns};
use crate::topics::{self, Topic};

/// Samples waiting to go out; past this the newest are dropped.
const QUEUE: usize = 1024;
/// The most points a trajectory command may have.
pub const MAX_TRAJECTORY_POINTS: usize = 1000;
/// The most bytes a trajectory command may have.
const MAX_TRAJECTORY_BYTES: usize = 1 << 20;

/// The stop command.
pub const STOP: Topic = Topic {
    name: "hephaestus/stop",
    ty: "std_msgs/msg/Empty",
    qos: Qos::reliable(10),
};
/// The trajectory command.
pub const JOINT_TRAJECTORY: Topic = Topic {
    name: "hephaestus/joint_trajectory",
    ty: "trajectory_msgs/msg/JointTrajectory",
    qos: Qos::reliable(10),
};

/// Where the session goes, and what it takes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveOptions {
    /// The router: `tcp/HOST:PORT` (checked: [`keys::endpoint`]).
    pub endpoint: String,
    /// The ROS domain.
    pub domain: u32,
    /// The namespace, without its outer slashes (empty: none).
    pub namespace: String,
    /// The node's name in the ROS graph ([`keys::NODE`], or the world's [`keys::WORLD_NODE`]).
    pub node: &'static str,
    /// Take trajectory commands (stop is always taken, where there is an arm to stop).
    pub commands: bool,
}

/// Why the session could not be opened.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// An endpoint that is none of zenoh's TCP ones, or a domain ROS does not have.
    #[error(transparent)]
    Name(#[from] keys::NameError),
    /// zenoh refused (its configuration, a declaration).
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn zenoh_error(e: impl std::fmt::Display) -> LiveError {
    LiveError::Zenoh(e.to_string())
}

/// What the commands from ROS act on.
pub struct Commands {
    /// Set by a sample on the stop topic: the run's stop flag (none: nothing to stop, and no
    /// subscription to the stop topic).
    pub stop: Option<Arc<AtomicBool>>,
    /// Where trajectory commands go (with `commands`), each checked for its size and numbers.
    pub trajectories: Option<SyncSender<JointTrajectory>>,
    /// Said once for each thing worth a person's attention (a router gone, a command refused).
    pub say: Arc<dyn Fn(String) + Send + Sync>,
}

/// What a subscription does with each sample: its key, its payload.
type OnSample = Box<dyn Fn(&str, &[u8]) + Send + Sync>;

/// One sample to send.
#[derive(Clone)]
struct Sample {
    topic: String,
    ty: &'static str,
    cdr: Vec<u8>,
    /// Its topic is `transient_local` (the URDF): kept, and sent again to late joiners.
    latched: bool,
}

/// How often latched samples are sent again. rmw_zenoh serves `transient_local` history to a
/// late subscriber by a query; a bench that sends its few latched samples again every few
/// seconds reaches every late subscriber without answering queries.
const LATCHED_AGAIN: Duration = Duration::from_secs(5);

/// The bench on the network: a thread that connects (and, the router absent, tries again every
/// second), declares the node, its publishers and subscriptions, and sends what the outlets
/// hand it; undeclared (its tokens gone from the graph) when dropped.
pub struct Session {
    samples: Option<SyncSender<Sample>>,
    thread: Option<JoinHandle<()>>,
    closing: Arc<AtomicBool>,
    node: Arc<std::sync::Mutex<Option<Node>>>,
}

/// Entity ids within the session: the node is 0, its publishers and subscriptions follow.
struct Ids(u64);

impl Ids {
    fn next(&mut self) -> u64 {
        self.0 += 1;
        self.0
    }
}

/// A session connected, with everything it declared (kept for as long as it lives).
struct Connected {
    session: zenoh::Session,
    publishers: HashMap<String, Publishing>,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

impl Session {
    /// Start the bench's session to `options.endpoint` (checked now), taking commands into
    /// `commands`. An absent router is no error: it is said once, samples are dropped until it
    /// answers, and the session connects when it does.
    pub fn open(options: &LiveOptions, commands: Commands) -> Result<Session, LiveError> {
        keys::endpoint(&options.endpoint)?;
        keys::domain(options.domain)?;
        let (samples, queued) = std::sync::mpsc::sync_channel(QUEUE);
        let closing = Arc::new(AtomicBool::new(false));
        let node = Arc::new(std::sync::Mutex::new(None));
        let thread = {
            let (options, closing, node) = (options.clone(), closing.clone(), node.clone());
            std::thread::Builder::new()
                .name("zenoh".into())
                .spawn(move || run(&options, &commands, &queued, &closing, &node))
                .map_err(zenoh_error)?
        };
        Ok(Session {
            samples: Some(samples),
            thread: Some(thread),
            closing,
            node,
        })
    }

    /// An outlet the bench's topics go out through.
    pub fn outlet(&self) -> Box<dyn Outlet> {
        Box::new(ZenohOutlet {
            samples: self.samples.clone(),
        })
    }

    /// The node as its tokens name it, once connected.
    pub fn node(&self) -> Option<Node> {
        self.node.lock().ok()?.clone()
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.closing.store(true, Ordering::SeqCst);
        self.samples.take();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Open a client session and declare the node, its publishers and its subscriptions.
fn connect(options: &LiveOptions, commands: &Commands) -> Result<(Connected, Node), LiveError> {
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"client\"".to_owned()),
        ("connect/endpoints", format!("[\"{}\"]", options.endpoint)),
        ("connect/timeout_ms", "1000".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        config.insert_json5(key, &value).map_err(zenoh_error)?;
    }
    let session = zenoh::open(config).wait().map_err(zenoh_error)?;
    let node = Node {
        zid: session.zid().to_string(),
        domain: options.domain,
        namespace: options.namespace.clone(),
        name: options.node.into(),
        id: 0,
    };
    let liveliness = session.liveliness();
    let mut tokens = vec![
        liveliness
            .declare_token(node.token())
            .wait()
            .map_err(zenoh_error)?,
    ];
    let mut ids = Ids(0);
    let mut publishers = HashMap::new();
    for topic in topics::PUBLISHED {
        let name = qualified(&options.namespace, topic.name);
        let token = node.entity_token(ids.next(), Kind::Publisher, &name, topic.ty, topic.qos);
        tokens.push(
            liveliness
                .declare_token(token.clone())
                .wait()
                .map_err(zenoh_error)?,
        );
        let key = keys::data_key(options.domain, &name, topic.ty);
        let publisher = (session.declare_publisher(key))
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(zenoh_error)?;
        publishers.insert(name, Publishing::new(publisher, &token));
    }
    let mut subscribers = Vec::new();
    let mut subscription = |topic: Topic, on: OnSample| -> Result<(), LiveError> {
        let name = qualified(&options.namespace, topic.name);
        let token = node.entity_token(ids.next(), Kind::Subscription, &name, topic.ty, topic.qos);
        tokens.push(liveliness.declare_token(token).wait().map_err(zenoh_error)?);
        // Any hash: a stop is taken however its type is hashed; a trajectory checks its own.
        let key = format!(
            "{}/{}/{}/*",
            options.domain,
            name.trim_matches('/'),
            crate::types::dds_name(topic.ty)
        );
        let subscriber = (session.declare_subscriber(key))
            .callback(move |sample| on(sample.key_expr().as_str(), &sample.payload().to_bytes()))
            .wait()
            .map_err(zenoh_error)?;
        subscribers.push(subscriber);
        Ok(())
    };
    if let Some(stop) = commands.stop.clone() {
        let said = commands.say.clone();
        subscription(
            STOP,
            Box::new(move |_, _| {
                // Always honoured: a stop is safe whatever came with it.
                stop.store(true, Ordering::SeqCst);
                said("STOP (from ROS: hephaestus/stop)".into());
            }),
        )?;
    }
    if let (true, Some(trajectories)) = (options.commands, commands.trajectories.clone()) {
        let said = commands.say.clone();
        subscription(
            JOINT_TRAJECTORY,
            Box::new(move |key, bytes| take_trajectory(key, bytes, &trajectories, &*said)),
        )?;
    }
    let connected = Connected {
        session,
        publishers,
        _tokens: tokens,
        _subscribers: subscribers,
    };
    Ok((connected, node))
}

/// The session's thread: connect (again and again while the router is absent, its samples
/// dropped), then send every sample queued, saying when the router goes and comes back.
fn run(
    options: &LiveOptions,
    commands: &Commands,
    queued: &Receiver<Sample>,
    closing: &AtomicBool,
    node: &std::sync::Mutex<Option<Node>>,
) {
    let say = &*commands.say;
    let absent = || {
        say(format!(
            "ROS 2: no zenoh router answers at {}: nothing is published until it does (the run goes on)",
            options.endpoint
        ))
    };
    let mut said_absent = false;
    let mut latched: HashMap<String, Sample> = HashMap::new();
    let mut connected = loop {
        if closing.load(Ordering::SeqCst) {
            return;
        }
        match connect(options, commands) {
            Ok((c, n)) => {
                if let Ok(mut slot) = node.lock() {
                    *slot = Some(n);
                }
                break c;
            }
            Err(e) => {
                tracing::debug!("{e}");
                if !said_absent {
                    absent();
                    said_absent = true;
                }
                // The samples meanwhile go nowhere (the latched kept); tried again in a second.
                let until = std::time::Instant::now() + Duration::from_secs(1);
                while std::time::Instant::now() < until && !closing.load(Ordering::SeqCst) {
                    while let Ok(s) = queued.try_recv() {
                        if s.latched {
                            latched.insert(s.topic.clone(), s);
                        }
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
        }
    };
    // Said once each way: connected, gone, back.
    let mut router = said_absent.then_some(false);
    let mut checked = std::time::Instant::now() - Duration::from_secs(1);
    let mut latched_sent = std::time::Instant::now() - LATCHED_AGAIN;
    while !closing.load(Ordering::SeqCst) {
        match queued.recv_timeout(Duration::from_millis(50)) {
            Ok(s) => {
                if s.latched {
                    latched.insert(s.topic.clone(), s.clone());
                    latched_sent = std::time::Instant::now();
                }
                send(&mut connected.publishers, s);
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if latched_sent.elapsed() >= LATCHED_AGAIN {
            latched_sent = std::time::Instant::now();
            for s in latched.values() {
                send(&mut connected.publishers, s.clone());
            }
        }
        if checked.elapsed() >= Duration::from_millis(500) {
            checked = std::time::Instant::now();
            let now = connected.session.info().routers_zid().wait().next().is_some();
            if router != Some(now) {
                if now {
                    say(format!(
                        "ROS 2: connected to the zenoh router at {}",
                        options.endpoint
                    ));
                    // Whoever joined meanwhile gets the latched samples now.
                    latched_sent = std::time::Instant::now() - LATCHED_AGAIN;
                } else {
                    absent();
                }
                router = Some(now);
            }
        }
    }
    let _ = connected.session.close().wait();
}

/// A trajectory command, checked before anything else sees it: its type's hash (another
/// definition under the same name would be read wrong), its size, its joints, its numbers
/// (finite), its times (increasing); refused ones are said, never sent on.
fn take_trajectory(
    key: &str,
    bytes: &[u8],
    into: &SyncSender<JointTrajectory>,
    say: &(dyn Fn(String) + Send + Sync),
) {
    let refused = |why: String| say(format!("a joint_trajectory from ROS was refused: {why}"));
    let want = crate::types::rihs01(JointTrajectory::TYPE);
    let hash = key.rsplit('/').next().unwrap_or_default();
    if hash != want {
        return refused(format!(
            "its type hash {hash} is not {want}: another JointTrajectory"
        ));
    }
    if bytes.len() > MAX_TRAJECTORY_BYTES {
        return refused(format!("{} bytes is more than a command may be", bytes.len()));
    }
    let traj = match JointTrajectory::from_cdr(bytes) {
        Ok(t) => t,
        Err(e) => return refused(format!("no JointTrajectory: {e}")),
    };
    if traj.points.is_empty() || traj.points.len() > MAX_TRAJECTORY_POINTS {
        return refused(format!(
            "{} points (1–{MAX_TRAJECTORY_POINTS})",
            traj.points.len()
        ));
    }
    let mut last = None;
    for (k, p) in traj.points.iter().enumerate() {
        if p.positions.len() != traj.joint_names.len() || !p.positions.iter().all(|v| v.is_finite()) {
            return refused(format!("point {k}: positions are not one finite number a joint"));
        }
        let t = p.time_from_start.nanos();
        if last.is_some_and(|l| t <= l) {
            return refused(format!("point {k}: times must increase"));
        }
        last = Some(t);
    }
    if let Err(TrySendError::Full(_)) = into.try_send(traj) {
        refused("the arm has commands waiting already".into());
    }
}

/// A publisher with its sequence and GID.
struct Publishing {
    publisher: zenoh::pubsub::Publisher<'static>,
    sequence: i64,
    gid: [u8; 16],
}

impl Publishing {
    fn new(publisher: zenoh::pubsub::Publisher<'static>, token: &str) -> Publishing {
        Publishing {
            publisher,
            sequence: 0,
            gid: keys::gid(token),
        }
    }
}

/// Send one sample on its topic's publisher, with its attachment.
fn send(publishers: &mut HashMap<String, Publishing>, s: Sample) {
    let Some(p) = publishers.get_mut(&s.topic) else {
        // Only the bench's own topics are declared; another is not sent.
        tracing::debug!("no publisher for {} ({})", s.topic, s.ty);
        return;
    };
    p.sequence += 1;
    let now = i64::try_from(wall_clock_ns()).unwrap_or(i64::MAX);
    let attachment = keys::attachment(p.sequence, now, &p.gid).to_vec();
    if let Err(e) = p.publisher.put(s.cdr).attachment(attachment).wait() {
        tracing::debug!("{}: {e}", s.topic);
    }
}

/// The bench's topics handed to the session's sender, never waiting.
struct ZenohOutlet {
    samples: Option<SyncSender<Sample>>,
}

impl Outlet for ZenohOutlet {
    fn put(&mut self, topic: &str, ty: &'static str, qos: Qos, _ns: u64, cdr: &[u8]) {
        if let Some(samples) = &self.samples {
            // Full (a slow or absent router): this one is dropped, the run goes on.
            let _ = samples.try_send(Sample {
                topic: topic.to_owned(),
                ty,
                cdr: cdr.to_vec(),
                latched: qos.transient_local,
            });
        }
    }
}
