//! Replaying the independent example scenario through the node gives the
//! offline pipeline's poses, bit for bit, for each kind of method; and the
//! messages carry them faithfully.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use beaconloc::pipeline::{locate, resolve_models};
use beaconloc_ros::core::NodeCore;
use beaconloc_ros::node::{MemorySink, Node, Out, Sink};
use beaconloc_ros::params::NodeParams;

fn example() -> beaconloc::Scenario {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario");
    beaconloc_io::read_scenario(&dir).unwrap().0
}

#[test]
fn replay_gives_the_offline_poses() {
    let s = example();
    for method in ["pf", "trilat-gn", "knn3"] {
        let params = NodeParams { method: method.into(), particles: 500, ..NodeParams::default() };
        let settings = params.validate().unwrap();
        let models: Vec<_> = resolve_models(&s, settings.default_model, settings.calibrate).into_iter().map(|(m, _)| m).collect();
        let (offline, _) = locate(&s, settings.method, &models, &settings.config, &mut ()).unwrap();
        assert!(offline.len() > 300, "{method}: {}", offline.len());

        let core = NodeCore::new(settings, &s, !s.odom.is_empty()).unwrap();
        let mut mem = MemorySink::default();
        let mut node = Node::new(core, vec![&mut mem as &mut dyn Sink]).keeping_poses();
        node.replay(&s, 0.0, &AtomicBool::new(false)).unwrap();
        let report = node.into_report();
        assert_eq!(report.poses, offline, "{method}");

        // Every estimate went out as bl_pose with its time and position.
        let poses: Vec<_> = mem
            .messages
            .iter()
            .filter_map(|(t, o)| match o {
                Out::Pose(p) => Some((t.clone(), (**p).clone())),
                _ => None,
            })
            .collect();
        assert_eq!(poses.len(), offline.len());
        for ((topic, p), e) in poses.iter().zip(&offline) {
            assert_eq!(topic, "/beacon_localization/bl_pose");
            assert_eq!((p.pose.pose.position.x, p.pose.pose.position.y), (e.x_m, e.y_m));
            assert!((p.header.stamp.as_secs_f64() - e.t_s).abs() < 1e-9);
            assert_eq!(p.header.frame_id, "map");
            let c = &p.pose.covariance;
            assert!(c[0] > 0.0 && c[7] > 0.0 && c[0] * c[7] >= c[1] * c[1], "{method}: not a covariance {c:?}");
            assert_eq!(c[1], c[6]);
        }
        let tags = mem.messages.iter().filter(|(_, o)| matches!(o, Out::Tag(_))).count();
        assert_eq!(tags, s.rssi.len());
    }
}

#[test]
fn pf_publishes_map_to_odom_consistent_with_the_pose() {
    let s = example();
    let settings = NodeParams { particles: 300, ..NodeParams::default() }.validate().unwrap();
    let core = NodeCore::new(settings, &s, true).unwrap();
    let mut mem = MemorySink::default();
    let mut node = Node::new(core, vec![&mut mem as &mut dyn Sink]).keeping_poses();
    node.replay(&s, 0.0, &AtomicBool::new(false)).unwrap();
    // After each bl_pose comes its map -> odom; composed with the odometry
    // at the same stamp it must give the pose back.
    let mut last_odom = None;
    let mut pose = None;
    let mut checked = 0;
    let mut yaw_var = Vec::new();
    for (_, o) in &mem.messages {
        match o {
            Out::Tf(tf) if tf.transforms[0].header.frame_id == "odom" => last_odom = Some(tf.transforms[0].clone()),
            Out::Pose(p) => pose = Some((**p).clone()),
            Out::Tf(tf) if tf.transforms[0].header.frame_id == "map" => {
                let (m, p, od) = (&tf.transforms[0], pose.clone().unwrap(), last_odom.clone().unwrap());
                assert_eq!(m.child_frame_id, "odom");
                assert_eq!(m.header.stamp, p.header.stamp);
                let yaw = m.transform.rotation.yaw().unwrap();
                let (s, c) = yaw.sin_cos();
                let (ox, oy) = (od.transform.translation.x, od.transform.translation.y);
                let x = m.transform.translation.x + c * ox - s * oy;
                let y = m.transform.translation.y + s * ox + c * oy;
                assert!((x - p.pose.pose.position.x).abs() < 1e-9 && (y - p.pose.pose.position.y).abs() < 1e-9);
                let th = beaconloc::wrap_angle(yaw + od.transform.rotation.yaw().unwrap());
                assert!(beaconloc::wrap_angle(th - p.pose.pose.orientation.yaw().unwrap()).abs() < 1e-9);
                let var_yaw = p.pose.covariance[35];
                assert!(var_yaw > 0.0 && var_yaw <= std::f64::consts::PI.powi(2), "heading variance {var_yaw}");
                yaw_var.push(var_yaw);
                checked += 1;
            }
            _ => {}
        }
    }
    assert!(checked > 300, "{checked}");
    // The uniform start knows no heading; motion makes it observable.
    let n = yaw_var.len();
    let mut late = yaw_var[n / 2..].to_vec();
    late.sort_by(f64::total_cmp);
    eprintln!("heading variance: first {:.3}, median of the second half {:.4} rad^2", yaw_var[0], late[late.len() / 2]);
    assert!(yaw_var[0] > 1.0, "{}", yaw_var[0]);
    assert!(late[late.len() / 2] < 0.1, "{}", late[late.len() / 2]);
}

#[test]
fn static_messages_describe_the_beacons() {
    let s = example();
    let settings = NodeParams { method: "trilat-gn".into(), ..NodeParams::default() }.validate().unwrap();
    let core = NodeCore::new(settings, &s, false).unwrap();
    let tf = core.beacons_tf(0.0);
    assert_eq!(tf.transforms.len(), 3);
    for (t, b) in tf.transforms.iter().zip(&s.beacons) {
        assert_eq!(t.child_frame_id, format!("beacon_{}", b.id));
        assert_eq!((t.transform.translation.x, t.transform.translation.y), (b.position.x, b.position.y));
    }
    let m = core.markers(0.0);
    assert_eq!(m.markers.len(), 6);
    assert_eq!(m.markers[1].text, "A");
    // Distances: exact input gives the model's range.
    let mut est = Vec::new();
    let mut core = core;
    for k in 0..20 {
        core.push_rssi(beaconloc::RssiSample { t_s: 0.1 * k as f64, beacon: 1, rssi_dbm: -70.0 }, &mut est);
    }
    let d = core.distances_msg(2.0);
    assert_eq!(d.beacons.len(), 1);
    assert_eq!(d.beacons[0].tag_id, "B");
    assert!((d.beacons[0].distance - core.models()[1].range_for(-70.0)).abs() < 1e-9);
    assert!(d.beacons[0].distance_sigma > 0.0);
}

#[test]
fn publish_tf_false_leaves_map_to_odom_to_another_node() {
    let s = example();
    let settings = NodeParams { particles: 200, publish_tf: false, ..NodeParams::default() }.validate().unwrap();
    let core = NodeCore::new(settings, &s, true).unwrap();
    let mut mem = MemorySink::default();
    let mut node = Node::new(core, vec![&mut mem as &mut dyn Sink]).keeping_poses();
    node.replay(&s, 0.0, &AtomicBool::new(false)).unwrap();
    let map_tf = mem.messages.iter().filter(|(_, o)| matches!(o, Out::Tf(t) if t.transforms[0].header.frame_id == "map")).count();
    let poses = mem.messages.iter().filter(|(_, o)| matches!(o, Out::Pose(_))).count();
    assert_eq!(map_tf, 0);
    assert!(poses > 300);
}

#[test]
fn live_tags_of_other_groups_and_unknown_beacons_are_counted_not_used() {
    use beaconloc_bag::msg::beaconloc_msgs::LocationTag;
    use beaconloc_bag::msg::builtin_interfaces::Time;
    use beaconloc_bag::msg::std_msgs::Header;
    let s = example();
    let settings = NodeParams { method: "trilat-gn".into(), group_id: 7, ..NodeParams::default() }.validate().unwrap();
    let mut core = NodeCore::new(settings, &s, false).unwrap();
    let tag = |id: &str, group: u32, nanosec: u32| LocationTag {
        header: Header { stamp: Time { sec: 10, nanosec }, frame_id: "base_link".into() },
        tag_id: id.into(),
        group_id: group,
        rssi: -65.0,
    };
    let mut out = Vec::new();
    core.push_tag(&tag("A", 7, 0), &mut out);
    core.push_tag(&tag("A", 8, 1), &mut out);
    core.push_tag(&tag("Q", 7, 2), &mut out);
    core.push_tag(&tag("B", 7, 1_500_000_000), &mut out);
    let st = core.stats();
    assert_eq!((st.tags, st.other_group, st.unknown_tags, st.bad_stamps), (4, 1, 1, 1));
    let d = core.distances_msg(10.5);
    assert_eq!(d.beacons.iter().map(|b| b.tag_id.as_str()).collect::<Vec<_>>(), ["A"]);
}
