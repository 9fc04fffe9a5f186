//! The policy's observation rows (DESIGN "Contracts", `vms_config::obs`) from a robot state, the
//! reference it tracks and the actions taken: the one code path that the training environment
//! and a robot runtime share. The builder keeps what an episode accumulates — the last action
//! a_{t−1} and the K-step proprioceptive history — and writes the teacher row [s_tea, g_tea], the
//! teacher row with the history behind it, the history alone, and the student row [s_stu, g_stu].
//! The export's observation spec (`vms_actor::obs_spec`) describes exactly what is written here.

use std::collections::VecDeque;

use vms_robot::G1_DOF;

use crate::obs::{Layout, ObsLayouts};
use crate::reference::Reference;
use crate::state::{rot6d, KinState};

/// An episode's observation state and its row writers.
#[derive(Debug, Clone)]
pub struct ObsBuilder {
    layouts: ObsLayouts,
    /// a_{t−1}: the raw action of the previous control step (zeros at the start).
    last_action: [f64; G1_DOF],
    /// The last K steps' features [q, q̇, ω, Δr(6D), a], oldest first.
    history: VecDeque<Vec<f32>>,
    /// Δz: the episode's vertical shift of the reference [m] (`TrackingEnv::reference_lift`;
    /// 0 unless set): Δp compares the robot with the reference raised by it.
    reference_lift: f64,
}

impl ObsBuilder {
    pub fn new(layouts: ObsLayouts) -> ObsBuilder {
        ObsBuilder {
            layouts,
            last_action: [0.0; G1_DOF],
            history: VecDeque::new(),
            reference_lift: 0.0,
        }
    }

    /// Sets Δz, the vertical shift of the reference for the episode (before `reset`).
    pub fn set_reference_lift(&mut self, dz: f64) {
        self.reference_lift = dz;
    }

    pub fn layouts(&self) -> &ObsLayouts {
        &self.layouts
    }

    /// a_{t−1}.
    pub fn last_action(&self) -> &[f64; G1_DOF] {
        &self.last_action
    }

    /// Starts an episode at `state`, compared with frame `frame` of `reference`: no last action,
    /// and a history of K copies of this state's features.
    pub fn reset(&mut self, state: &KinState, reference: &Reference, frame: usize) {
        self.last_action = [0.0; G1_DOF];
        self.history.clear();
        let first = self.step_features(state, reference, frame);
        for _ in 0..self.layouts.params.history {
            self.history.push_back(first.clone());
        }
    }

    /// Records the state that `action` led to (now compared with frame `frame`).
    pub fn push(
        &mut self,
        state: &KinState,
        reference: &Reference,
        frame: usize,
        action: &[f64; G1_DOF],
    ) {
        self.last_action = *action;
        let feat = self.step_features(state, reference, frame);
        if self.history.len() >= self.layouts.params.history {
            self.history.pop_front();
        }
        self.history.push_back(feat);
    }

    /// One history step's features [q, q̇, ω (root frame), rot6d(Rᵀ R_ref(t)), a_{t−1}].
    fn step_features(&self, s: &KinState, reference: &Reference, frame: usize) -> Vec<f32> {
        let r = reference.frame(frame);
        let w_local = s.root_rot.inverse() * s.root_ang_vel;
        let mut out = Vec::with_capacity(self.layouts.history_features());
        out.extend(s.q.iter().map(|&x| x as f32));
        out.extend(s.q_vel.iter().map(|&x| x as f32));
        out.extend(w_local.iter().map(|&x| x as f32));
        out.extend(
            rot6d(&(s.root_rot.inverse() * r.root_rot))
                .iter()
                .map(|&x| x as f32),
        );
        out.extend(self.last_action.iter().map(|&x| x as f32));
        out
    }

    /// Writes the teacher observation [s_tea, g_tea] of `s` at frame `frame` into `out`
    /// (cleared first); the goal previews frames t+1 … t+H, clamped to the clip.
    pub fn teacher_obs(&self, s: &KinState, rf: &Reference, frame: usize, out: &mut Vec<f32>) {
        out.clear();
        let mut r = rf.frame(frame);
        r.lift(self.reference_lift);
        let inv = s.root_rot.inverse();
        let mut w = Writer::new(out, &self.layouts.teacher_state);
        w.put("q", s.q.iter().copied());
        w.put("q_vel", s.q_vel.iter().copied());
        w.put("root_lin_vel", (inv * s.root_lin_vel).iter().copied());
        w.put("root_ang_vel", (inv * s.root_ang_vel).iter().copied());
        w.put(
            "keybody_pos",
            s.keybody_pos_local.iter().flat_map(|p| [p.x, p.y, p.z]),
        );
        w.put("keybody_rot6d", s.keybody_rot_local.iter().flat_map(rot6d));
        w.put(
            "root_pos_error",
            (inv * (r.root_pos - s.root_pos)).iter().copied(),
        );
        w.put("root_rot_error6d", rot6d(&(inv * r.root_rot)));
        w.put("last_action", self.last_action.iter().copied());
        w.done();
        let mut w = Writer::new(out, &self.layouts.teacher_goal);
        for h in 1..=self.layouts.params.horizon {
            let g = rf.frame(frame + h);
            w.put_future(h, "q_ref", g.q.iter().copied());
            w.put_future(h, "q_vel_ref", g.q_vel.iter().copied());
            w.put_future(
                h,
                "keybody_pos_ref",
                g.keybody_pos_local.iter().flat_map(|p| [p.x, p.y, p.z]),
            );
            w.put_future(
                h,
                "keybody_rot6d_ref",
                g.keybody_rot_local.iter().flat_map(rot6d),
            );
        }
        w.done();
    }

    /// Writes the K-step proprioceptive history [s_{t−K+1} … s_t] (oldest first; the student
    /// state, what the history encoder reads) into `out` (cleared first).
    pub fn history_obs(&self, out: &mut Vec<f32>) {
        out.clear();
        for h in &self.history {
            out.extend_from_slice(h);
        }
        debug_assert_eq!(out.len(), self.layouts.student_state.dim());
    }

    /// Writes the teacher observation with the K-step history behind it, [s_tea, g_tea, h]
    /// (the row of a teacher with a history encoder), into `out`.
    pub fn teacher_history_obs(
        &self,
        s: &KinState,
        rf: &Reference,
        frame: usize,
        out: &mut Vec<f32>,
    ) {
        self.teacher_obs(s, rf, frame, out);
        for h in &self.history {
            out.extend_from_slice(h);
        }
    }

    /// Writes the student observation [s_stu (K steps, oldest first), g_stu] at frame `frame`
    /// into `out`.
    pub fn student_obs(&self, rf: &Reference, frame: usize, out: &mut Vec<f32>) {
        self.history_obs(out);
        let mut w = Writer::new(out, &self.layouts.student_goal);
        for h in 1..=self.layouts.params.horizon {
            let g = rf.frame(frame + h);
            w.put_future(h, "q_ref", g.q.iter().copied());
            w.put_future(h, "q_vel_ref", g.q_vel.iter().copied());
            w.put_future(
                h,
                "keybody_rot6d_ref",
                g.keybody_rot_local.iter().flat_map(rot6d),
            );
        }
        w.done();
    }
}

/// Appends fields in layout order; a name or size that disagrees with the layout is a bug.
pub(crate) struct Writer<'a> {
    out: &'a mut Vec<f32>,
    layout: &'a Layout,
    i: usize,
}

impl<'a> Writer<'a> {
    pub(crate) fn new(out: &'a mut Vec<f32>, layout: &'a Layout) -> Writer<'a> {
        Writer { out, layout, i: 0 }
    }
    pub(crate) fn put(&mut self, name: &str, values: impl IntoIterator<Item = f64>) {
        let f = &self.layout.fields[self.i];
        assert_eq!(
            f.name, name,
            "observation field order disagrees with layout {}",
            self.layout.name
        );
        self.fill(name, values);
    }
    /// `put` for the field `t+{h}/{name}` of the reference window (checked without formatting).
    fn put_future(&mut self, h: usize, name: &str, values: impl IntoIterator<Item = f64>) {
        let f = &self.layout.fields[self.i];
        let matches = f
            .name
            .strip_prefix("t+")
            .and_then(|r| r.split_once('/'))
            .is_some_and(|(k, n)| k.parse::<usize>() == Ok(h) && n == name);
        assert!(
            matches,
            "observation field order disagrees with layout {}: t+{h}/{name} where it has {}",
            self.layout.name, f.name
        );
        self.fill(name, values);
    }
    fn fill(&mut self, name: &str, values: impl IntoIterator<Item = f64>) {
        let f = &self.layout.fields[self.i];
        let before = self.out.len();
        self.out.extend(values.into_iter().map(|x| x as f32));
        assert_eq!(
            self.out.len() - before,
            f.dim,
            "field {name} of {} has the wrong size",
            self.layout.name
        );
        self.i += 1;
    }
    pub(crate) fn done(self) {
        assert_eq!(
            self.i,
            self.layout.fields.len(),
            "layout {} not filled",
            self.layout.name
        );
    }
}
