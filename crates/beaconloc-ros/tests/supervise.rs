//! The supervisor in the node, without DDS: the node replays the example
//! scenario while a stand-in for nav2_amcl (an [`AmclSource`]) answers each
//! `bl_pose` with an `amcl_pose` 10 m away, until it receives an
//! `initialpose`, and at the pose itself afterwards (AMCL took the
//! re-initialization). Deterministic: the same run as the DDS test in
//! crates/beaconloc-cli/tests/ros.rs, with the transport replaced by memory.

use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;
use std::sync::atomic::AtomicBool;

use beaconloc::amcl::supervisor::SupervisorStats;
use beaconloc_bag::msg::geometry_msgs::PoseWithCovarianceStamped;
use beaconloc_ros::core::NodeCore;
use beaconloc_ros::node::{AmclSource, Node, Out, Sink};
use beaconloc_ros::params::NodeParams;

#[derive(Default)]
struct Seen {
    poses: Vec<PoseWithCovarianceStamped>,
    inits: Vec<(String, PoseWithCovarianceStamped)>,
}

struct Recorder(Rc<RefCell<Seen>>);

impl Sink for Recorder {
    fn send(&mut self, topic: &str, out: &Out) -> beaconloc_ros::Result<()> {
        let mut s = self.0.borrow_mut();
        match out {
            Out::Pose(p) => s.poses.push((**p).clone()),
            Out::InitialPose(p) => s.inits.push((topic.to_string(), (**p).clone())),
            _ => {}
        }
        Ok(())
    }
}

/// Answers the last bl_pose, `offset_m` away in x until an initialpose was seen.
struct FakeAmcl {
    seen: Rc<RefCell<Seen>>,
    offset_m: f64,
    answered: usize,
}

impl AmclSource for FakeAmcl {
    fn poll_amcl(&mut self, poses: &mut Vec<PoseWithCovarianceStamped>) -> beaconloc_ros::Result<()> {
        let s = self.seen.borrow();
        if s.poses.len() > self.answered {
            self.answered = s.poses.len();
            let mut m = s.poses[s.poses.len() - 1].clone();
            if s.inits.is_empty() {
                m.pose.pose.position.x += self.offset_m;
            }
            m.pose.covariance = [0.0; 36];
            m.pose.covariance[0] = 0.0025;
            m.pose.covariance[7] = 0.0025;
            m.pose.covariance[35] = 0.01;
            poses.push(m);
        }
        Ok(())
    }
}

fn run(supervise: bool, offset_m: f64) -> (Seen, Option<SupervisorStats>) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/peers/example-scenario");
    let mut s = beaconloc_io::read_scenario(&dir).unwrap().0;
    s.rssi.retain(|r| r.t_s <= 60.0);
    s.odom.retain(|o| o.t_s <= 60.0);
    let settings = NodeParams { supervise, particles: 500, ..NodeParams::default() }.validate().unwrap();
    let core = NodeCore::new(settings, &s, true).unwrap();
    let seen = Rc::new(RefCell::new(Seen::default()));
    let mut rec = Recorder(seen.clone());
    let mut amcl = FakeAmcl { seen: seen.clone(), offset_m, answered: 0 };
    let mut node = Node::new(core, vec![&mut rec as &mut dyn Sink]).keeping_poses().with_amcl_source(&mut amcl);
    node.replay(&s, 0.0, &AtomicBool::new(false)).unwrap();
    let stats = node.core().supervisor().map(|s| s.stats().clone());
    drop(node);
    let seen = seen.replace(Seen::default());
    (seen, stats)
}

#[test]
fn supervise_far_amcl_gets_one_initialpose_at_the_ble_fix() {
    let (seen, stats) = run(true, 10.0);
    let st = stats.unwrap();
    assert_eq!(seen.inits.len(), 1, "{st:?}");
    assert_eq!(st.reinits, 1);
    let (topic, init) = &seen.inits[0];
    assert_eq!(topic, "/initialpose");
    assert_eq!(init.header.frame_id, "map");
    let t = init.header.stamp.as_secs_f64();
    let fix = seen.poses.iter().find(|p| p.header.stamp == init.header.stamp).expect("a bl_pose at the initialpose's stamp");
    assert_eq!(init.pose.pose.position, fix.pose.pose.position);
    let (ci, cf) = (&init.pose.covariance, &fix.pose.covariance);
    // The BLE covariance plus the default 1 m floor; z, roll, pitch left 0 (AMCL ignores them).
    assert!((ci[0] - cf[0] - 1.0).abs() < 1e-12 && (ci[7] - cf[7] - 1.0).abs() < 1e-12);
    assert_eq!((ci[1], ci[6], ci[14]), (cf[1], cf[1], 0.0));
    let uniform = std::f64::consts::PI.powi(2) / 3.0;
    assert!((ci[35] - uniform).abs() < 1e-12 || (ci[35] <= 0.09 && ci[35] == cf[35]), "yaw variance {}", ci[35]);
    // The hold: 3 s from the first comparison (the second bl_pose, answered after the first).
    let t1 = seen.poses[1].header.stamp.as_secs_f64();
    assert!(t >= t1 + 3.0 && t <= t1 + 10.0, "initialpose at {t}, first comparison at {t1}");
    assert!(st.comparisons > 40 && st.episodes == 1, "{st:?}");
}

#[test]
fn supervise_agreeing_amcl_gets_none_and_supervise_off_does_nothing() {
    let (seen, stats) = run(true, 0.0);
    let st = stats.unwrap();
    assert!(seen.inits.is_empty(), "{st:?}");
    assert!(st.comparisons > 40 && st.reinits == 0, "{st:?}");
    let (seen, stats) = run(false, 10.0);
    assert!(seen.inits.is_empty() && stats.is_none());
}
