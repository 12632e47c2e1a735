//! The Foxglove server as the app meets it: a WebSocket client speaking
//! `foxglove.sdk.v1` (the SDK's name for the WebSocket protocol) sees the bench's topics advertised with their `ros2msg` schemas,
//! subscribes, and gets each message's CDR with its log time; beyond loopback the gate lets
//! through only the client that brings the token.

#![cfg(feature = "foxglove")]
#![allow(clippy::unwrap_used)]

use std::net::TcpStream;
use std::time::{Duration, Instant};

use hephaestus_ros2::foxglove::FoxgloveServer;
use hephaestus_ros2::keys::Qos;
use hephaestus_ros2::msgs::{JointState, Message, StringMsg};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message as Ws, WebSocket};

const TOKEN: &str = "00112233445566778899aabbccddeeff";

fn connect(url: &str) -> Result<WebSocket<TcpStream>, tungstenite::Error> {
    let mut request = url.into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let uri = request.uri().clone();
    let stream = TcpStream::connect((uri.host().unwrap(), uri.port_u16().unwrap())).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    tungstenite::client(request, stream)
        .map(|(ws, _)| {
            // Short reads from now on: see `first_message`.
            ws.get_ref()
                .set_read_timeout(Some(Duration::from_millis(100)))
                .unwrap();
            ws
        })
        .map_err(|e| match e {
            tungstenite::HandshakeError::Failure(e) => e,
            tungstenite::HandshakeError::Interrupted(_) => tungstenite::Error::ConnectionClosed,
        })
}

/// Subscribe to `topic` once advertised; the first message on it: (log time, payload).
fn first_message(
    ws: &mut WebSocket<TcpStream>,
    topic: &str,
    mut feed: impl FnMut(),
) -> (serde_json::Value, u64, Vec<u8>) {
    let t = Instant::now();
    let mut channel = None;
    loop {
        assert!(t.elapsed() < Duration::from_secs(10), "nothing on {topic}");
        feed();
        // Short reads: the messages fed meanwhile reach a subscription made a moment ago.
        let got = match ws.read() {
            Ok(m) => m,
            Err(tungstenite::Error::Io(e)) if e.kind() == std::io::ErrorKind::WouldBlock => continue,
            Err(e) => panic!("{e}"),
        };
        match got {
            Ws::Text(text) => {
                let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
                if doc["op"] == "advertise" {
                    for c in doc["channels"].as_array().unwrap() {
                        if c["topic"] == topic {
                            let sub = serde_json::json!({
                                "op": "subscribe",
                                "subscriptions": [{"id": 7, "channelId": c["id"]}],
                            });
                            ws.send(Ws::text(sub.to_string())).unwrap();
                            channel = Some(c.clone());
                        }
                    }
                }
            }
            Ws::Binary(b) if b[0] == 1 && channel.is_some() => {
                assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
                let ns = u64::from_le_bytes(b[5..13].try_into().unwrap());
                return (channel.unwrap(), ns, b[13..].to_vec());
            }
            _ => {}
        }
    }
}

#[test]
fn the_app_sees_each_topic_with_its_schema_and_gets_its_cdr() {
    let server = FoxgloveServer::start("127.0.0.1:0", None).unwrap();
    assert!(server.url().starts_with("ws://127.0.0.1:"));
    let mut outlet = server.outlet();
    let js = JointState {
        name: vec!["base_yaw".into()],
        position: vec![0.25],
        ..JointState::default()
    };
    let topic = "/lab/b1/joint_states";
    outlet.put(topic, JointState::TYPE, Qos::reliable(10), 42, &js.to_cdr());
    let mut ws = connect(&server.url()).unwrap();
    let (channel, ns, payload) = first_message(&mut ws, topic, || {
        outlet.put(topic, JointState::TYPE, Qos::reliable(10), 42, &js.to_cdr());
    });
    assert_eq!(channel["encoding"], "cdr");
    assert_eq!(channel["schemaName"], "sensor_msgs/msg/JointState");
    assert_eq!(channel["schemaEncoding"], "ros2msg");
    assert_eq!(
        channel["schema"].as_str().unwrap(),
        hephaestus_ros2::types::msgdef(JointState::TYPE)
    );
    assert_eq!(ns, 42);
    assert_eq!(JointState::from_cdr(&payload).unwrap(), js);
}

#[test]
fn a_latched_topic_reaches_a_client_that_connects_after_it_was_sent() {
    let server = FoxgloveServer::start("127.0.0.1:0", None).unwrap();
    let mut outlet = server.outlet();
    let urdf = StringMsg {
        data: "<robot name=\"hephaestus\"/>".into(),
    };
    let latched = hephaestus_ros2::topics::ROBOT_DESCRIPTION.qos;
    outlet.put("/robot_description", StringMsg::TYPE, latched, 5, &urdf.to_cdr());
    let mut ws = connect(&server.url()).unwrap();
    // Nothing fed: the one message there was comes on subscribing.
    let (_, ns, payload) = first_message(&mut ws, "/robot_description", || {});
    assert_eq!(ns, 5);
    assert_eq!(StringMsg::from_cdr(&payload).unwrap(), urdf);
}

#[test]
fn a_topic_sent_only_as_it_changes_reaches_a_client_that_subscribes_after() {
    // The sorter's state, volatile: two transitions before the client comes; it gets the last.
    let server = FoxgloveServer::start("127.0.0.1:0", None).unwrap();
    let mut outlet = server.outlet();
    let state = hephaestus_ros2::topics::STATE.qos;
    assert!(!state.transient_local);
    for (ns, said) in [(7, "find"), (9, "approach")] {
        let msg = StringMsg { data: said.into() };
        outlet.put("/hephaestus/state", StringMsg::TYPE, state, ns, &msg.to_cdr());
    }
    let mut ws = connect(&server.url()).unwrap();
    let (_, ns, payload) = first_message(&mut ws, "/hephaestus/state", || {});
    assert_eq!(ns, 9);
    assert_eq!(StringMsg::from_cdr(&payload).unwrap().data, "approach");
}

#[test]
fn beyond_loopback_only_the_client_with_the_token_gets_through() {
    let server = FoxgloveServer::start("0.0.0.0:0", Some(TOKEN)).unwrap();
    let port = server.addr().port();
    assert_eq!(server.url(), format!("ws://0.0.0.0:{port}/?token={TOKEN}"));
    for bad in [
        format!("ws://127.0.0.1:{port}/"),
        format!("ws://127.0.0.1:{port}/?token=00112233445566778899aabbccddeefe"),
    ] {
        match connect(&bad) {
            Err(tungstenite::Error::Http(r)) => assert_eq!(r.status(), 401, "{bad}"),
            other => panic!("{bad}: {:?}", other.map(|_| "connected")),
        }
    }
    let mut outlet = server.outlet();
    let mut ws = connect(&format!("ws://127.0.0.1:{port}/?token={TOKEN}")).unwrap();
    let (_, _, payload) = first_message(&mut ws, "/joint_states", || {
        outlet.put(
            "/joint_states",
            JointState::TYPE,
            Qos::reliable(10),
            1,
            &JointState::default().to_cdr(),
        );
    });
    assert_eq!(JointState::from_cdr(&payload).unwrap(), JointState::default());
}
