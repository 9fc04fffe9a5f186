//! The tracking environment: kinematic playback scores perfectly, segment vs step-wise rewards,
//! the layout hash, exact replay from a seed, and randomization within its ranges.

use std::sync::Arc;

use vms_motion::builtin;
use vms_robot::{Robot, G1_DOF};
use vms_sim::env::{EnvConfig, Reference, TrackingEnv};
use vms_sim::obs::{LayoutParams, ObsLayouts};
use vms_sim::reward::{tracking_terms, RewardConfig, TrackingMode};

fn reference(name: &str) -> Reference {
    let robot = Robot::g1();
    let spec = builtin::catalog().iter().find(|s| s.name == name).unwrap();
    Reference::new(builtin::generate(spec, robot).unwrap(), robot)
}

#[test]
fn kinematic_playback_tracks_perfectly() {
    let robot = Robot::g1();
    let r = reference("walk_forward");
    let out = vms_sim::replay::replay(robot, &r, &RewardConfig::default(), 5);
    assert_eq!(out.len(), r.clip.frames());
    for (t, (terms, e)) in out.iter().enumerate() {
        assert!(
            e.mpkpe_mm < 1.0 && e.pos_mm < 1.0 && e.mpjpe_rad < 1e-4 && e.vel < 1e-3,
            "frame {t}: {e:?}"
        );
        for (name, v) in [
            "root_pos",
            "root_vel",
            "root_rot",
            "keybody_pos",
            "keybody_vel",
            "keybody_rot",
        ]
        .iter()
        .zip(terms.values())
        {
            assert!(v > 0.99, "frame {t}: {name} = {v}");
        }
    }
}

#[test]
fn segment_reward_relaxes_stepwise_matching() {
    let r = reference("walk_forward");
    let seg = RewardConfig::default();
    let step = RewardConfig {
        mode: TrackingMode::Stepwise,
        ..RewardConfig::default()
    };
    let t = 200;
    let window: Vec<_> = (0..=5).map(|tau| r.frame(t + tau)).collect();
    // in sync: identical
    let robot = r.frame(t);
    let (a, b) = (
        tracking_terms(&seg, &robot, &window),
        tracking_terms(&step, &robot, &window),
    );
    assert_eq!(a.total(&seg), b.total(&step));
    // lagging by 3 frames: never worse
    let lag = r.frame(t - 3);
    let (a, b) = (
        tracking_terms(&seg, &lag, &window),
        tracking_terms(&step, &lag, &window),
    );
    assert!(a.total(&seg) >= b.total(&step));
    assert!(a.root_pos >= b.root_pos && a.keybody_pos >= b.keybody_pos);
    // 3 frames ahead of the reference: the window holds its state, so strictly better
    let ahead = r.frame(t + 3);
    let (a, b) = (
        tracking_terms(&seg, &ahead, &window),
        tracking_terms(&step, &ahead, &window),
    );
    assert!(
        a.root_pos > b.root_pos + 1e-6 && (a.root_pos - 1.0).abs() < 1e-12,
        "{} vs {}",
        a.root_pos,
        b.root_pos
    );
    assert!(a.keybody_pos >= b.keybody_pos);
    // global mode scores world-frame keybodies: a root offset lowers it, not the local mode
    let mut shifted = r.frame(t);
    shifted.root_pos.x += 0.2;
    for p in shifted.keybody_pos.iter_mut() {
        p.x += 0.2;
    }
    let glob = RewardConfig {
        mode: TrackingMode::Global,
        ..RewardConfig::default()
    };
    let (g, s) = (
        tracking_terms(&glob, &shifted, &window),
        tracking_terms(&step, &shifted, &window),
    );
    assert!(g.keybody_pos < 0.1 && (s.keybody_pos - 1.0).abs() < 1e-12);
}

#[test]
fn layout_hash_follows_the_dimensions() {
    let p = LayoutParams {
        horizon: 5,
        history: 10,
        keybodies: 9,
    };
    let a = ObsLayouts::new(p);
    assert_eq!(a.hash(), ObsLayouts::new(p).hash());
    assert_ne!(
        a.hash(),
        ObsLayouts::new(LayoutParams { horizon: 6, ..p }).hash()
    );
    assert_ne!(
        a.hash(),
        ObsLayouts::new(LayoutParams { history: 4, ..p }).hash()
    );
    assert_eq!(
        a.teacher_state.dim(),
        23 + 23 + 3 + 3 + 27 + 54 + 3 + 6 + 23
    );
    assert_eq!(a.teacher_goal.dim(), 5 * (23 + 23 + 27 + 54));
    assert_eq!(a.student_state.dim(), 10 * (23 + 23 + 3 + 6 + 23));
    assert_eq!(a.student_goal.dim(), 5 * (23 + 23 + 54));
    assert_eq!(
        a.teacher_state.field("last_action").unwrap().offset,
        a.teacher_state.dim() - 23
    );
}

fn env(seed: u64) -> TrackingEnv {
    let robot = Robot::g1();
    let refs = Arc::new(vec![reference("walk_forward"), reference("squat")]);
    TrackingEnv::new(robot, refs, EnvConfig::default(), seed)
}

#[test]
fn observations_fill_their_layouts() {
    let e = env(1);
    let mut o = Vec::new();
    e.teacher_obs(&mut o);
    assert_eq!(o.len(), e.layouts().teacher_dim());
    e.critic_obs(&mut o);
    assert_eq!(o.len(), e.layouts().critic_dim());
    e.student_obs(&mut o);
    assert_eq!(o.len(), e.layouts().student_dim());
    assert!(o.iter().all(|x| x.is_finite()));
}

#[test]
fn a_seed_reproduces_an_episode_exactly() {
    let run = |seed| {
        let mut e = env(seed);
        let mut log = Vec::new();
        for k in 0..40 {
            let a: [f64; G1_DOF] = std::array::from_fn(|i| 0.1 * ((k * 7 + i) as f64).sin());
            let s = e.step(&a);
            log.push((s.reward, e.robot_state().root_pos, s.terminated()));
            if s.terminated() || s.truncated {
                break;
            }
        }
        (e.episode.clone(), log)
    };
    let (ia, la) = run(42);
    let (ib, lb) = run(42);
    assert_eq!(ia, ib);
    assert_eq!(la, lb);
    let (ic, _) = run(43);
    assert_ne!(ia, ic);
}

#[test]
fn randomization_stays_in_its_ranges() {
    let mut e = env(0);
    let cfg = EnvConfig::default().randomization;
    for seed in 0..40 {
        e.reset(seed);
        let ep = &e.episode;
        assert!(ep.friction >= cfg.friction[0] && ep.friction <= cfg.friction[1]);
        assert!(ep.base_mass_offset.abs() <= 3.0);
        assert!(ep.motor_strength.iter().all(|s| (0.9..=1.1).contains(s)));
        assert!(ep.default_pos_offset.iter().all(|d| d.abs() <= 0.01));
        assert!(ep.start_frame + 1 < e.reference().clip.frames());
    }
    // pushes happen at the configured interval with bounded kicks
    let mut cfg = EnvConfig::default();
    cfg.randomization.push_interval_s = [0.2, 0.4];
    cfg.termination.root_height_dev = 10.0;
    cfg.termination.keybody_dev = 100.0;
    cfg.termination.tilt_dev = 10.0;
    let robot = Robot::g1();
    let mut e = TrackingEnv::new(robot, Arc::new(vec![reference("squat")]), cfg, 5);
    for _ in 0..60 {
        if e.step(&[0.0; G1_DOF]).truncated {
            break;
        }
    }
    assert!(e.episode.pushes.len() >= 3, "{:?}", e.episode.pushes);
    for (_, kick) in &e.episode.pushes {
        assert!(kick[0].abs() <= 0.5 && kick[1].abs() <= 0.5 && kick[2] == 0.0);
        assert!(kick[3..].iter().all(|w| w.abs() <= 0.5));
    }
    // Angular kicks as well as linear ones (paper: "additional linear and angular velocities").
    assert!(
        e.episode
            .pushes
            .iter()
            .any(|(_, k)| k[3..].iter().any(|w| w.abs() > 0.05)),
        "{:?}",
        e.episode.pushes
    );
}

#[test]
fn vec_env_is_deterministic_across_thread_counts() {
    use vms_sim::vec_env::VecEnv;
    let robot = Robot::g1();
    let refs = Arc::new(vec![reference("walk_forward"), reference("kick")]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut v = VecEnv::new(robot, refs.clone(), EnvConfig::default(), 3, 9);
            let mut log = Vec::new();
            for k in 0..30 {
                let a: Vec<f32> = (0..3 * G1_DOF)
                    .map(|i| 0.3 * ((k * 31 + i) as f32).sin())
                    .collect();
                v.step(&a);
                log.push((v.rewards(), v.terminated(), v.teacher_obs()));
            }
            log
        })
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a, b);
    let obs = &a[0].2;
    let e = env(0);
    assert_eq!(obs.len(), 3 * e.layouts().teacher_dim());
}

#[test]
fn penalty_scale_scales_only_the_penalties_and_dt_scales_the_sum() {
    use vms_sim::reward::RewardTerms;
    let terms = RewardTerms {
        root_pos: 0.5,
        keybody_pos: 0.25,
        action_rate: 2.0,
        torque_limits: 1.0,
        ..Default::default()
    };
    let full = RewardConfig::default();
    let c = full.clone();
    // 1.5·0.5 + 3·0.25 − 0.1·2 − 5·1
    assert!((terms.total(&c) - (0.75 + 0.75 - 0.2 - 5.0)).abs() < 1e-12);
    let half = RewardConfig {
        penalty_scale: 0.5,
        ..full
    };
    assert!((terms.total(&half) - (1.5 - 0.5 * 5.2)).abs() < 1e-12);
    assert!((terms.tracking_total(&half) - 1.5).abs() < 1e-12);
    // The environment multiplies the sum by Δt = 0.02 s unless told not to.
    let robot = Robot::g1();
    let refs = Arc::new(vec![reference("stand")]);
    let step_reward = |scale_by_dt: bool| {
        let mut cfg = EnvConfig::default();
        cfg.reward.scale_by_dt = scale_by_dt;
        let mut e = TrackingEnv::new(robot, refs.clone(), cfg, 5);
        e.reset(11);
        let r = e.step(&[0.0; G1_DOF]);
        (r.reward, r.terms.total(&e.config.reward))
    };
    let (scaled, total) = step_reward(true);
    assert!((scaled - 0.02 * total).abs() < 1e-12, "{scaled} vs {total}");
    let (plain, total) = step_reward(false);
    assert!((plain - total).abs() < 1e-12);
}

/// An env on the `stand` clip under `cfg` with nominal physics (no randomization, no RSI noise),
/// reset at a fixed seed.
fn nominal_stand(mut cfg: EnvConfig) -> TrackingEnv {
    cfg.rsi = vms_sim::env::RsiNoise::off();
    cfg.randomization.enabled = false;
    let mut e = TrackingEnv::new(Robot::g1(), Arc::new(vec![reference("stand")]), cfg, 5);
    e.reset(3);
    e
}

#[test]
fn stand_gains_keep_zero_actions_up_where_the_training_gains_fall() {
    use vms_sim::env::GainSet;
    let steps_up = |gains: GainSet| {
        let mut e = nominal_stand(EnvConfig {
            gains,
            ..EnvConfig::default()
        });
        let mut n = 0;
        loop {
            let r = e.step(&[0.0; G1_DOF]);
            n += 1;
            if r.terminated() || r.truncated || n == 150 {
                return (n, r.terminated());
            }
        }
    };
    // The training (PBHC) gains do not balance the robot: it falls within about 1.2 s; the
    // stand gains hold it until the clip ends or for the whole 3 s.
    let (training, fell) = steps_up(GainSet::Robot);
    assert!(
        fell && training < 100,
        "training gains: {training} steps, fell {fell}"
    );
    let (stand, fell) = steps_up(GainSet::Stand);
    assert!(
        !fell && stand >= training,
        "stand gains: {stand} steps, fell {fell}"
    );
}

/// The assistive root wrench (`runner.assist`) holds up a robot that the training gains alone
/// let fall: zero actions on `stand` fall within ~1.2 s unassisted and stand the whole 3 s at
/// s = 1, the root near the reference; envs start with no assist (evaluation never sets it).
#[test]
fn the_assist_holds_up_what_the_training_gains_let_fall() {
    let run = |scale: f64| {
        let mut e = nominal_stand(EnvConfig::default());
        assert_eq!(e.assist_scale, 0.0, "an env never assists unless told");
        e.assist_scale = scale;
        let mut n = 0;
        let mut worst: f64 = 0.0;
        loop {
            let r = e.step(&[0.0; G1_DOF]);
            n += 1;
            let (s, g) = (e.robot_state(), e.reference().frame(e.frame()));
            worst = worst.max((s.root_pos - g.root_pos).norm());
            if r.terminated() || r.truncated || n == 150 {
                return (n, r.terminated(), worst);
            }
        }
    };
    let (unassisted, fell, _) = run(0.0);
    assert!(
        fell && unassisted < 100,
        "unassisted: {unassisted} steps, fell {fell}"
    );
    let (assisted, fell, worst) = run(1.0);
    assert!(
        !fell && assisted > unassisted,
        "assisted: {assisted} steps, fell {fell}"
    );
    assert!(
        worst < 0.1,
        "assisted root within {worst} m of the reference"
    );
}

/// The termination curriculum's slack s widens every termination threshold by 1 + s: the robot
/// that the training gains let fall is terminated later (its fall has to go twice as far at
/// s = 1), and an env starts with no slack (evaluation never sets it).
#[test]
fn termination_slack_widens_the_thresholds() {
    let run = |slack: f64| {
        let mut e = nominal_stand(EnvConfig::default());
        assert_eq!(
            e.termination_slack, 0.0,
            "an env is never lenient unless told"
        );
        e.termination_slack = slack;
        let mut n = 0;
        let mut drop: f64 = 0.0;
        loop {
            let r = e.step(&[0.0; G1_DOF]);
            n += 1;
            let (s, g) = (e.robot_state(), e.reference().frame(e.frame()));
            drop = drop.max(g.root_pos.z - s.root_pos.z);
            if r.terminated() || r.truncated || n == 150 {
                return (n, r.terminated(), drop);
            }
        }
    };
    let t = EnvConfig::default().termination;
    let (strict, fell, _) = run(0.0);
    assert!(fell && strict < 100, "strict: {strict} steps, fell {fell}");
    let (lenient, fell_lenient, drop) = run(1.0);
    assert!(
        lenient > strict,
        "slack 1: {lenient} steps against {strict} strict (fell {fell_lenient})"
    );
    assert!(
        drop > t.root_height_dev,
        "the lenient episode outlived a {drop} m drop, beyond the strict {} m",
        t.root_height_dev
    );
}

/// The segment reward after a step looks at exactly the frames the observation before it
/// previewed; the push interval is in seconds of policy steps (Δt = decimation · 5 ms).
#[test]
fn reward_window_is_the_previewed_goal_and_pushes_follow_the_policy_rate() {
    let robot = Robot::g1();
    let mut cfg = EnvConfig::default();
    cfg.randomization.push_interval_s = [0.5, 0.5];
    cfg.termination.root_height_dev = 10.0;
    cfg.termination.keybody_dev = 100.0;
    cfg.termination.tilt_dev = 10.0;
    assert!((cfg.policy_dt() - 0.02).abs() < 1e-12);
    let mut e = TrackingEnv::new(robot, Arc::new(vec![reference("squat")]), cfg, 9);
    e.reset_at(9, 0, 0).unwrap();
    for _ in 0..60 {
        let preview: Vec<usize> = e.goal_frames().collect();
        assert_eq!(preview.len(), e.config.horizon);
        assert_eq!(preview[0], e.frame() + 1);
        if e.step(&[0.0; G1_DOF]).truncated {
            break;
        }
        let window: Vec<usize> = e.reward_window_frames().collect();
        assert_eq!(window, preview, "the window must be the previewed frames");
    }
    let steps: Vec<usize> = e.episode.pushes.iter().map(|(s, _)| *s).collect();
    assert!(steps.len() >= 2, "{steps:?}");
    for w in steps.windows(2) {
        assert_eq!(w[1] - w[0], 25, "0.5 s at 50 Hz: {steps:?}");
    }
}

/// Adaptive episode starts: terminations move the start law towards the clip where they happen
/// (a floor keeps the other), restarts follow the law, and the run is the same on any number of
/// threads.
#[test]
fn adaptive_sampling_favours_where_episodes_fail_and_stays_deterministic() {
    use vms_sim::vec_env::VecEnv;
    let robot = Robot::g1();
    // `stand` is easy with zero actions for a few steps; the kick falls (tight termination).
    let refs = Arc::new(vec![reference("stand"), reference("kick")]);
    let mut cfg = EnvConfig::default();
    cfg.sampling.adaptive = true;
    cfg.sampling.ema = 0.2;
    cfg.randomization.enabled = false;
    cfg.rsi = vms_sim::env::RsiNoise::off();
    cfg.gains = vms_sim::env::GainSet::Stand;
    cfg.termination.keybody = vms_sim::env::KeybodyTermination::World;
    cfg.termination.keybody_dev = 0.15;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut v = VecEnv::new(robot, refs.clone(), cfg.clone(), 8, 4);
            let mut log = Vec::new();
            for _ in 0..40 {
                v.step(&vec![0.0; 8 * G1_DOF]);
                let starts: Vec<(usize, usize)> = v
                    .envs
                    .iter()
                    .map(|e| (e.episode.motion, e.episode.start_frame))
                    .collect();
                log.push((v.terminated(), starts, v.sampling_weights()));
            }
            log
        })
    };
    let a = run(1);
    assert_eq!(a, run(2));
    let fails: usize = a.iter().map(|s| s.0.iter().filter(|&&t| t).count()).sum();
    assert!(fails > 0, "no termination to adapt to");
    let w = &a.last().unwrap().2;
    assert_eq!(w[0].0, "stand");
    let total: f64 = w.iter().map(|x| x.1).sum();
    assert!((total - 1.0).abs() < 1e-9, "{w:?}");
    // Only the kick fails: it gets everything but the floor's share of the stand, 0.1 × 1/2.
    assert!((w[0].1 - 0.05).abs() < 1e-9, "{w:?}");
    // Every start is a valid frame of its clip.
    for (_, starts, _) in &a {
        for &(m, f) in starts {
            assert!(f + 1 < refs[m].clip.frames());
        }
    }
    // Uniform starts report 1/M per clip.
    let u = VecEnv::new(robot, refs.clone(), EnvConfig::default(), 2, 4).sampling_weights();
    assert_eq!(u.iter().map(|x| x.1).collect::<Vec<_>>(), vec![0.5, 0.5]);
    eprintln!("start law after {fails} terminations: {w:?}");
}

/// The PD baseline's action puts the joint targets q_default + δ + scale · a on the next
/// reference frame's joints, also with a randomized default pose δ.
#[test]
fn the_reference_action_targets_the_next_frames_joints() {
    let robot = Robot::g1();
    let mut cfg = EnvConfig::default();
    cfg.randomization.enabled = true;
    cfg.randomization.default_pos = [-0.05, 0.05];
    let r = reference("arm_wave");
    let mut e = TrackingEnv::new(robot, Arc::new(vec![r.clone()]), cfg, 3);
    e.reset_at(3, 0, 10).unwrap();
    let delta = e.episode.default_pos_offset;
    assert!(delta.iter().any(|d| d.abs() > 1e-3), "{delta:?}");
    let a = e.reference_action();
    let next = r.frame(11);
    let nominal = robot.default_pose();
    for i in 0..G1_DOF {
        let target = nominal[i] + delta[i] + robot.config.action_scale * a[i];
        assert!(
            (target - next.q[i]).abs() < 1e-9,
            "joint {i}: {target} vs {}",
            next.q[i]
        );
    }
}

/// `action_scale = "effort"`: scale_j = 0.25 · τmax_j / kp_j per joint (BeyondMimic), the
/// reference action still targets the next frame's joints, and an action under it is the same
/// target as the action rescaled joint by joint under the robot's one scale: the two envs step
/// identically.
#[test]
fn the_effort_action_scale_is_a_quarter_of_each_joints_effort_over_its_stiffness() {
    use vms_sim::env::ActionScale;
    let robot = Robot::g1();
    let r = reference("arm_wave");
    let refs = Arc::new(vec![r.clone()]);
    let effort_cfg = EnvConfig {
        action_scale: ActionScale::Effort,
        ..EnvConfig::default()
    };
    let mut e = TrackingEnv::new(robot, refs.clone(), effort_cfg, 3);
    let mut u = TrackingEnv::new(robot, refs, EnvConfig::default(), 3);
    let scale = *e.action_scale();
    for (j, s) in scale.iter().enumerate() {
        let want = 0.25 * robot.model.dof_joint(j).limit.effort / robot.config.joint[j].kp;
        assert!((s - want).abs() < 1e-12, "joint {j}: {s} vs {want}");
        assert_eq!(u.action_scale()[j], robot.config.action_scale);
    }
    assert!(
        scale.iter().any(|s| (s - scale[0]).abs() > 0.01),
        "not one scale: {scale:?}"
    );
    e.reset_at(3, 0, 10).unwrap();
    u.reset_at(3, 0, 10).unwrap();
    let (a, next, nominal) = (e.reference_action(), r.frame(11), robot.default_pose());
    let delta = e.episode.default_pos_offset;
    for j in 0..G1_DOF {
        assert!(
            (nominal[j] + delta[j] + scale[j] * a[j] - next.q[j]).abs() < 1e-9,
            "joint {j}"
        );
    }
    for k in 0..20 {
        let a: [f64; G1_DOF] = std::array::from_fn(|j| 0.3 * ((j + k) as f64).sin());
        let b: [f64; G1_DOF] = std::array::from_fn(|j| a[j] * scale[j] / robot.config.action_scale);
        e.step(&a);
        u.step(&b);
        let (p, q) = (e.robot_state(), u.robot_state());
        assert!((p.root_pos - q.root_pos).norm() < 1e-9, "step {k}");
        assert!(
            p.q.iter().zip(&q.q).all(|(x, y)| (x - y).abs() < 1e-9),
            "step {k}"
        );
    }
}

/// Residual actions (`action = "residual"`): the base of the targets is the next reference
/// frame's joints (plus δ), so that the reference action is −δ / scale, and a zero action
/// drives the robot exactly as the PD baseline of absolute actions does, step for step, through
/// the reference's motion and its termination.
#[test]
fn residual_actions_are_corrections_around_the_next_reference_frame() {
    use vms_sim::env::ActionMode;
    let robot = Robot::g1();
    let r = reference("arm_wave");
    let refs = Arc::new(vec![r.clone()]);
    let mut cfg = EnvConfig {
        action: ActionMode::Residual,
        ..EnvConfig::default()
    };
    cfg.randomization.enabled = true;
    cfg.randomization.default_pos = [-0.05, 0.05];
    let mut e = TrackingEnv::new(robot, refs.clone(), cfg, 3);
    e.reset_at(3, 0, 10).unwrap();
    let delta = e.episode.default_pos_offset;
    let (a, b) = (e.reference_action(), e.action_base());
    let next = r.frame(11);
    for i in 0..G1_DOF {
        assert!(
            (b[i] - next.q[i] - delta[i]).abs() < 1e-12,
            "base of joint {i}"
        );
        let want = -delta[i] / robot.config.action_scale;
        assert!((a[i] - want).abs() < 1e-12, "joint {i}: {} vs {want}", a[i]);
    }

    // Nominal physics: zero residual actions = the absolute PD baseline.
    let run = |action: ActionMode, baseline: bool| {
        let mut cfg = EnvConfig {
            action,
            ..EnvConfig::default()
        };
        cfg.randomization.enabled = false;
        let mut e = TrackingEnv::new(robot, refs.clone(), cfg, 5);
        e.reset_at(5, 0, 0).unwrap();
        let (mut obs, mut errors) = (Vec::new(), Vec::new());
        for _ in 0..150 {
            let a = if baseline {
                e.reference_action()
            } else {
                [0.0; G1_DOF]
            };
            // The tracking errors (the reward's regularizers see the actions, which differ).
            let s = e.step(&a);
            errors.push(s.errors.values());
            if s.terminated() || s.truncated {
                break;
            }
        }
        // The joint state (the observation differs: it holds the last action).
        let st = e.robot_state();
        obs.extend(st.q.iter().chain(&st.q_vel).copied());
        (errors, obs, st.root_pos)
    };
    let (r_abs, o_abs, p_abs) = run(ActionMode::Absolute, true);
    let (r_res, o_res, p_res) = run(ActionMode::Residual, false);
    assert!(r_abs.len() > 20, "the baseline ran {} steps", r_abs.len());
    assert_eq!(r_abs.len(), r_res.len(), "episode lengths");
    for (t, (x, y)) in r_abs.iter().zip(&r_res).enumerate() {
        for k in 0..4 {
            assert!(
                (x[k] - y[k]).abs() < 1e-6,
                "step {t}: errors {x:?} vs {y:?}"
            );
        }
    }
    assert!((p_abs - p_res).norm() < 1e-6, "{p_abs} vs {p_res}");
    let d = o_abs
        .iter()
        .zip(&o_res)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-6, "joint states differ by {d}");
    // And a non-zero action moves the residual targets off the reference: other torques.
    let mut cfg = EnvConfig {
        action: ActionMode::Residual,
        ..EnvConfig::default()
    };
    cfg.randomization.enabled = false;
    let mut e = TrackingEnv::new(robot, refs, cfg, 5);
    e.reset_at(5, 0, 0).unwrap();
    e.step(&[0.0; G1_DOF]);
    let zero = *e.last_torques();
    e.reset_at(5, 0, 0).unwrap();
    e.step(&[0.5; G1_DOF]);
    assert!(e
        .last_torques()
        .iter()
        .zip(&zero)
        .any(|(x, y)| (x - y).abs() > 1.0));
}

/// A fall reports which termination threshold ended it: with only one threshold within reach,
/// the terminating step names that one and no other; a completed episode names none.
#[test]
fn a_termination_names_the_thresholds_its_step_exceeded() {
    use vms_sim::env::{FallCauses, Termination};
    // Zero actions under the training gains: the robot falls (see the test above).
    let end = |termination: Termination| {
        let mut e = nominal_stand(EnvConfig {
            termination,
            ..EnvConfig::default()
        });
        loop {
            let r = e.step(&[0.0; G1_DOF]);
            if r.terminated() || r.truncated {
                return r;
            }
        }
    };
    let far = 1e3;
    use vms_sim::env::KeybodyTermination::{EndEffectorHeight, World};
    // (mode, root_height_dev, end-effector or world keybody threshold, tilt_dev) → the one
    // cause expected: (height, tilt, world keybody, end-effector height).
    for (mode, thresholds, (root_height, tilt, keybody, end_effector)) in [
        (World, (0.1, far, far), (true, false, false, false)),
        (World, (far, far, 0.2), (false, true, false, false)),
        (World, (far, 0.2, far), (false, false, true, false)),
        (
            EndEffectorHeight,
            (far, 0.1, far),
            (false, false, false, true),
        ),
    ] {
        let r = end(Termination {
            root_height_dev: thresholds.0,
            keybody: mode,
            keybody_dev: thresholds.1,
            end_effector_height_dev: thresholds.1,
            tilt_dev: thresholds.2,
        });
        let expected = FallCauses {
            root_height,
            tilt,
            keybody,
            end_effector,
            non_finite: false,
        };
        assert!(r.terminated(), "{expected:?}");
        assert_eq!(r.fall, expected);
    }
    // Nothing within reach: the episode runs to the clip's end and names no threshold.
    for keybody in [World, EndEffectorHeight] {
        let none = end(Termination {
            root_height_dev: far,
            keybody,
            keybody_dev: far,
            end_effector_height_dev: far,
            tilt_dev: far,
        });
        assert!(none.truncated && !none.terminated());
        assert_eq!(none.fall, FallCauses::default());
    }
}

/// Horizontal drift never ends an episode under the default end-effector-height test, and
/// does under the world-frame keybody test: the standing clip moved 1.5 m sideways from frame 10
/// on (a reference the robot cannot follow; it starts at rest at frame 0).
#[test]
fn horizontal_drift_ends_an_episode_only_under_the_world_keybody_test() {
    use vms_sim::env::{KeybodyTermination, Termination};
    let robot = Robot::g1();
    let mut clip = reference("stand").clip.clone();
    for p in clip.root_pos.iter_mut().skip(10) {
        p.x += 1.5;
    }
    let refs = Arc::new(vec![Reference::new(clip, robot)]);
    for (keybody, ends) in [
        (KeybodyTermination::EndEffectorHeight, false),
        (KeybodyTermination::World, true),
    ] {
        let config = EnvConfig {
            termination: Termination {
                keybody,
                ..Termination::default()
            },
            randomization: vms_sim::env::Randomization {
                enabled: false,
                ..Default::default()
            },
            rsi: vms_sim::env::RsiNoise::off(),
            gains: vms_sim::env::GainSet::Stand,
            ..EnvConfig::default()
        };
        let mut e = TrackingEnv::new(robot, refs.clone(), config, 1);
        e.reset_at(1, 0, 0).unwrap();
        let mut last = None;
        for _ in 0..12 {
            let a = e.reference_action();
            let r = e.step(&a);
            let end = r.terminated();
            last = Some(r);
            if end {
                break;
            }
        }
        let r = last.unwrap();
        assert_eq!(r.terminated(), ends, "{keybody:?}: {:?}", r.fall);
        let want = if ends { 10 } else { 12 };
        assert_eq!(
            e.frame(),
            want,
            "{keybody:?}: stopped at frame {}",
            e.frame()
        );
        assert!(r.errors.keybody_dev_m > 1.0, "{}", r.errors.keybody_dev_m);
    }
}

/// The robot's lowest body point at its current state [m].
fn robot_lowest_z(e: &TrackingEnv) -> f64 {
    let s = e.robot_state();
    let root = nalgebra::Isometry3::from_parts(s.root_pos.into(), s.root_rot);
    let poses = vms_robot::forward_kinematics(&Robot::g1().model, &root, &s.q).unwrap();
    vms_robot::lowest_point_z(&Robot::g1().model, &poses)
}

#[test]
fn an_episode_starts_on_the_floor_whatever_height_the_clip_has_and_a_hop_stays_a_hop() {
    let robot = Robot::g1();
    let stand = reference("stand");
    for dz in [0.12, 0.0, -0.06] {
        // A floating, a grounded and a sunken clip, with a 20 cm hop in frames 10–14.
        let mut clip = stand.clip.clone();
        for (i, p) in clip.root_pos.iter_mut().enumerate() {
            p.z += dz + if (10..15).contains(&i) { 0.2 } else { 0.0 };
        }
        let r = Reference::new(clip, robot);
        let level = |r: &Reference| r.floor.as_ref().unwrap().level;
        assert!((level(&r) - (level(&stand) + dz)).abs() < 1e-9);
        assert_eq!(r.clearance(0), 0.0);
        assert!((r.clearance(12) - 0.2).abs() < 1e-6, "{}", r.clearance(12));
        // Default RSI noise (root height and joint angles noised), several seeds.
        let mut e = TrackingEnv::new(robot, Arc::new(vec![r]), EnvConfig::default(), 1);
        for seed in 0..4 {
            e.reset_at(seed, 0, 0).unwrap();
            let low = robot_lowest_z(&e);
            assert!(
                low.abs() < 1e-6,
                "clip at {dz:+} m: frame-0 start {low:.4} m off the floor"
            );
            e.reset_at(seed, 0, 12).unwrap();
            let low = robot_lowest_z(&e);
            assert!(
                (low - 0.2).abs() < 1e-6,
                "clip at {dz:+} m: the hop starts at {low:.4} m, not 0.2 m"
            );
        }
    }
}

/// One dip frame (a foot 9 cm under the floor) lifts none of the clip's starts into the air
/// (the frames around it, whose feet move fast, are the only non-stance frames, and their
/// lowest points are on the floor); the grounded reference stands on z = 0.
#[test]
fn one_dip_frame_does_not_lift_the_starts() {
    let robot = Robot::g1();
    let mut clip = reference("stand").clip.clone();
    clip.root_pos[30].z -= 0.09;
    let r = Reference::new(clip, robot);
    let f = r.floor.as_ref().unwrap();
    let flight: Vec<usize> = (0..r.clip.frames()).filter(|&t| f.flight(t)).collect();
    assert!(flight.iter().all(|t| (28..=32).contains(t)), "{flight:?}");
    assert!((0..r.clip.frames()).all(|t| r.clearance(t) < 1e-3));
    let low = |t: usize| r.track.lowest_z[t];
    assert!(
        low(0).abs() < 1e-3 && low(60).abs() < 1e-3,
        "{} {}",
        low(0),
        low(60)
    );
    let config = EnvConfig {
        rsi: vms_sim::env::RsiNoise::off(),
        ..EnvConfig::default()
    };
    let mut e = TrackingEnv::new(robot, Arc::new(vec![r]), config, 1);
    for t in [0, 29, 60] {
        e.reset_at(1, 0, t).unwrap();
        assert!(
            e.reference_lift().abs() < 1e-3,
            "frame {t}: lift {}",
            e.reference_lift()
        );
        assert!(robot_lowest_z(&e).abs() < 1e-6);
    }
}

/// One reference shift: an episode of a clip floating 12 cm above the floor starts on the floor
/// and its reference carries the same shift — no start bias in the root height error, in the
/// observation's Δp or in the evaluation's E_pos, during a PD replay of the clip.
#[test]
fn a_floating_clip_is_tracked_without_a_start_bias() {
    let robot = Robot::g1();
    let mut clip = reference("stand").clip.clone();
    for p in &mut clip.root_pos {
        p.z += 0.12;
    }
    let config = EnvConfig {
        rsi: vms_sim::env::RsiNoise::off(),
        randomization: vms_sim::env::Randomization {
            enabled: false,
            ..Default::default()
        },
        gains: vms_sim::env::GainSet::Stand,
        ..EnvConfig::default()
    };
    let mut e = TrackingEnv::new(
        robot,
        Arc::new(vec![Reference::new(clip, robot)]),
        config,
        1,
    );
    for start in [0, 40] {
        e.reset_at(1, 0, start).unwrap();
        assert!(robot_lowest_z(&e).abs() < 1e-6);
        let dz = e.robot_state().root_pos.z - e.reference_frame(start).root_pos.z;
        assert!(dz.abs() < 1e-6, "start bias {dz}");
        let mut obs = Vec::new();
        e.teacher_obs(&mut obs);
        let l = e.layouts().teacher_state.clone();
        let f = l
            .fields
            .iter()
            .find(|f| f.name == "root_pos_error")
            .unwrap();
        let dp = &obs[f.offset..f.offset + 3];
        assert!(dp.iter().all(|x| x.abs() < 1e-4), "Δp {dp:?}");
        for _ in 0..10 {
            let a = e.reference_action();
            let r = e.step(&a);
            let s = e.robot_state().root_pos.z - e.reference_frame(e.frame()).root_pos.z;
            assert!(s.abs() < 0.03, "root height error {s}");
            assert!(r.errors.pos_mm < 80.0, "E_pos {}", r.errors.pos_mm);
            assert!(!r.terminated());
        }
    }
}

/// The G1's left–right mirror (`vms_config::symmetry`) is the simulator's: the mirror tables
/// name the robot's joints in order, and an env on the mirrored clip (root y and the rotation
/// mirrored, joints by the joint mirror), driven by the mirrored actions, observes the mirror of
/// what the env on the clip observes — at the start and after 25 policy steps of physics.
#[test]
fn the_mirror_maps_an_episode_onto_the_mirrored_episode() {
    use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
    use vms_config::symmetry::{critic_mirror, g1_joint_mirror};
    let robot = Robot::g1();
    let names = robot.model.dof_names();
    let j = g1_joint_mirror();
    for (i, n) in names.iter().enumerate() {
        let m = names[j.index[i]];
        let flipped = n
            .replace("left", "L")
            .replace("right", "left")
            .replace('L', "right");
        assert_eq!(m, flipped, "joint {i} mirrors to {m}");
        let sign = if n.contains("roll") || n.contains("yaw") {
            -1.0
        } else {
            1.0
        };
        assert_eq!(j.sign[i], sign, "{n}");
    }
    let clip = reference("kick").clip;
    let mm = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, -1.0, 1.0));
    let mirror_rot = |r: &UnitQuaternion<f64>| {
        let m = mm * r.to_rotation_matrix().matrix() * mm;
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
    };
    let mirror_q = |q: &[f64; G1_DOF]| -> [f64; G1_DOF] {
        std::array::from_fn(|i| j.sign[i] as f64 * q[j.index[i]])
    };
    let mut mirrored = clip.clone();
    mirrored.name = "kick_mirrored".into();
    mirrored.root_pos = clip.root_pos.iter().map(|p| mm * p).collect();
    mirrored.root_rot = clip.root_rot.iter().map(mirror_rot).collect();
    mirrored.q = clip.q.iter().map(mirror_q).collect();
    let env_of = |c: vms_motion::MotionClip| {
        let mut cfg = EnvConfig {
            rsi: vms_sim::env::RsiNoise::off(),
            ..EnvConfig::default()
        };
        cfg.randomization.enabled = false;
        let mut e = TrackingEnv::new(robot, Arc::new(vec![Reference::new(c, robot)]), cfg, 5);
        e.reset_at(3, 0, 0).unwrap();
        e
    };
    let (mut a, mut b) = (env_of(clip), env_of(mirrored));
    let cm = critic_mirror(a.layouts()).unwrap();
    let (mut oa, mut ob, mut want) = (Vec::new(), Vec::new(), Vec::new());
    for step in 0..=25 {
        a.critic_obs(&mut oa);
        b.critic_obs(&mut ob);
        want.clear();
        cm.apply_rows(&oa, &mut want);
        let worst = want
            .iter()
            .zip(&ob)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        // Exact at the start; then up to the robot model's own small asymmetries and the
        // physics' rounding (measured ≤ 8.5e-3, mostly joint velocities).
        let bound = if step == 0 { 1e-4 } else { 0.02 };
        assert!(
            worst < bound,
            "step {step}: |mirror(obs) − obs(mirrored)| = {worst}"
        );
        let act: [f64; G1_DOF] =
            std::array::from_fn(|i| 0.3 * ((i as f64) * 0.7 + step as f64 * 0.1).sin());
        a.step(&act);
        b.step(&mirror_q(&act));
    }
}
