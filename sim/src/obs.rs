//! The one observation layout lives in `vms_config::obs` (so that the learner and the
//! coordinator know it without linking the simulator); the simulator fills it.

pub use vms_config::obs::*;

#[cfg(test)]
mod tests {
    use vms_robot::Robot;

    #[test]
    fn the_config_crate_knows_the_g1_sizes() {
        let robot = Robot::g1();
        assert_eq!(vms_config::G1_DOF, vms_robot::G1_DOF);
        assert_eq!(vms_config::G1_KEYBODIES, robot.keybodies.len());
        let cfg = vms_config::EnvConfig::default();
        assert_eq!(
            vms_config::g1_layouts(&cfg).hash(),
            crate::env::layouts(&cfg, robot).hash()
        );
    }
}

#[cfg(test)]
mod builtin_names {
    #[test]
    fn the_config_crate_lists_the_builtin_motions() {
        let names: Vec<&str> = vms_motion::builtin::catalog()
            .iter()
            .map(|s| s.name)
            .collect();
        assert_eq!(names, vms_config::BUILTIN_MOTIONS);
    }
}
