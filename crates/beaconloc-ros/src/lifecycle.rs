//! The managed-node (lifecycle) state machine of ROS 2
//! (design.ros2.org, "Managed nodes"; `lifecycle_msgs`), as nav2's
//! lifecycle_manager drives nav2_amcl: unconfigured -> (configure) inactive
//! -> (activate) active -> (deactivate) inactive -> (cleanup) unconfigured,
//! and shutdown from any of the three to finalized.
//!
//! Pure: the DDS node answers `change_state` / `get_state` from one
//! [`Lifecycle`] and hands each transition that succeeded to the node's
//! loop, which applies its effect (publishing only while active; cleanup
//! restarts the localizer; shutdown ends the run).

/// A primary state (`lifecycle_msgs/msg/State` ids).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// 1: created, not configured.
    Unconfigured,
    /// 2: configured, not processing or publishing.
    Inactive,
    /// 3: processing and publishing.
    Active,
    /// 4: shut down.
    Finalized,
}

impl State {
    /// The message id.
    pub fn id(self) -> u8 {
        match self {
            State::Unconfigured => 1,
            State::Inactive => 2,
            State::Active => 3,
            State::Finalized => 4,
        }
    }

    /// The message label.
    pub fn label(self) -> &'static str {
        match self {
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
        }
    }
}

/// A transition (`lifecycle_msgs/msg/Transition` ids).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    /// 1.
    Configure,
    /// 2.
    Cleanup,
    /// 3.
    Activate,
    /// 4.
    Deactivate,
    /// 5, 6, 7: shutdown from unconfigured, inactive or active.
    Shutdown,
}

impl Transition {
    /// The transition of a message id (0 and unknown ids: none).
    pub fn from_id(id: u8) -> Option<Transition> {
        Some(match id {
            1 => Transition::Configure,
            2 => Transition::Cleanup,
            3 => Transition::Activate,
            4 => Transition::Deactivate,
            5..=7 => Transition::Shutdown,
            _ => return None,
        })
    }

    /// The message label.
    pub fn label(self) -> &'static str {
        match self {
            Transition::Configure => "configure",
            Transition::Cleanup => "cleanup",
            Transition::Activate => "activate",
            Transition::Deactivate => "deactivate",
            Transition::Shutdown => "shutdown",
        }
    }

    /// The id of this transition out of `from` (shutdown's id depends on the state).
    pub fn id_from(self, from: State) -> u8 {
        match (self, from) {
            (Transition::Configure, _) => 1,
            (Transition::Cleanup, _) => 2,
            (Transition::Activate, _) => 3,
            (Transition::Deactivate, _) => 4,
            (Transition::Shutdown, State::Inactive) => 6,
            (Transition::Shutdown, State::Active) => 7,
            (Transition::Shutdown, _) => 5,
        }
    }
}

/// The state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lifecycle {
    state: State,
}

impl Lifecycle {
    /// Unconfigured, as a managed node starts.
    pub fn new() -> Lifecycle {
        Lifecycle { state: State::Unconfigured }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The transitions valid now, each with its goal state.
    pub fn available(&self) -> Vec<(Transition, State)> {
        use State::*;
        use Transition::*;
        match self.state {
            Unconfigured => vec![(Configure, Inactive), (Shutdown, Finalized)],
            Inactive => vec![(Cleanup, Unconfigured), (Activate, Active), (Shutdown, Finalized)],
            Active => vec![(Deactivate, Inactive), (Shutdown, Finalized)],
            Finalized => vec![],
        }
    }

    /// Takes `t` when it is valid now: the (start, goal) states; `None`
    /// (the state unchanged) when it is not.
    pub fn take(&mut self, t: Transition) -> Option<(State, State)> {
        let (_, goal) = self.available().into_iter().find(|(a, _)| *a == t)?;
        let start = self.state;
        self.state = goal;
        Some((start, goal))
    }
}

impl Default for Lifecycle {
    fn default() -> Self {
        Lifecycle::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transitions_follow_the_managed_node_design() {
        let mut l = Lifecycle::new();
        assert_eq!(l.state(), State::Unconfigured);
        assert_eq!(l.take(Transition::Activate), None, "activate before configure");
        assert_eq!(l.take(Transition::Configure), Some((State::Unconfigured, State::Inactive)));
        assert_eq!(l.take(Transition::Configure), None);
        assert_eq!(l.take(Transition::Activate), Some((State::Inactive, State::Active)));
        assert_eq!(l.take(Transition::Cleanup), None, "cleanup while active");
        assert_eq!(l.take(Transition::Deactivate), Some((State::Active, State::Inactive)));
        assert_eq!(l.take(Transition::Cleanup), Some((State::Inactive, State::Unconfigured)));
        assert_eq!(Transition::Shutdown.id_from(l.state()), 5);
        assert_eq!(l.take(Transition::Shutdown), Some((State::Unconfigured, State::Finalized)));
        assert!(l.available().is_empty());
        assert_eq!(l.take(Transition::Configure), None);
        for id in 1..=7 {
            assert!(Transition::from_id(id).is_some());
        }
        assert_eq!((Transition::from_id(0), Transition::from_id(8)), (None, None));
        assert_eq!((State::Active.id(), State::Active.label()), (3, "active"));
    }
}
