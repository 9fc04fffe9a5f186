//! Which observation a policy reads: the one name that the evaluator, the exporter's spec
//! (`vms.obs_spec`'s `observation`) and the deployable runtime share.

/// The observation a policy's actor reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationKind {
    /// The teacher's privileged observation o_t^p (proprioception, the reference's future
    /// window, the simulator's root state).
    Teacher,
    /// The teacher's observation with its K-step history behind (a teacher with a history
    /// encoder).
    TeacherHistory,
    /// The student's deployable observation o_t (proprioception and the reference window
    /// alone).
    Student,
}

impl ObservationKind {
    /// Every kind, in the order of the spec's documentation.
    pub const ALL: [ObservationKind; 3] = [
        ObservationKind::Teacher,
        ObservationKind::TeacherHistory,
        ObservationKind::Student,
    ];

    /// `teacher`, `teacher+history` or `student` (the spec's `observation`).
    pub fn name(self) -> &'static str {
        match self {
            ObservationKind::Teacher => "teacher",
            ObservationKind::TeacherHistory => "teacher+history",
            ObservationKind::Student => "student",
        }
    }

    /// The kind of a spec's `observation` name; `None` for any other string.
    pub fn from_name(name: &str) -> Option<ObservationKind> {
        ObservationKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether the policy reads simulator-only state (the root's world pose and velocity):
    /// a robot must supply it from elsewhere (motion capture, a state estimator).
    pub fn privileged(self) -> bool {
        self != ObservationKind::Student
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_others_are_unknown() {
        for k in ObservationKind::ALL {
            assert_eq!(ObservationKind::from_name(k.name()), Some(k));
        }
        for other in ["", "Teacher", "teacher+History", "student ", "history"] {
            assert_eq!(ObservationKind::from_name(other), None, "{other:?}");
        }
        assert!(ObservationKind::Teacher.privileged());
        assert!(ObservationKind::TeacherHistory.privileged());
        assert!(!ObservationKind::Student.privileged());
    }
}
