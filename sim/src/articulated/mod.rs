//! The articulated engine: the G1 as one kinematic tree in generalized coordinates (floating
//! base + 23 revolute joints), stepped with recursive algorithms instead of a maximal-coordinate
//! or dense multibody solver.
//!
//! Per physics step (dt = 5 ms, semi-implicit Euler):
//! 1. bias forces C(q, ν) (Coriolis, centrifugal, gravity) by the recursive Newton–Euler
//!    algorithm, and the joint-space inertia H(q) by the composite-rigid-body algorithm, both in
//!    world axes about the pelvis origin (spatial algebra in [`spatial`]); armature on the joint
//!    diagonal;
//! 2. the free velocity ν_free = ν + dt H⁻¹(τ − C) with the tree-sparse factor H = LᵀL
//!    ([`factor`]);
//! 3. ground contacts of the primitives ([`contact`]) and the joint limits that q would cross
//!    this step become impulse rows J; the Delassus matrix A = J H⁻¹ Jᵀ = (L⁻ᵀJᵀ)ᵀ(L⁻ᵀJᵀ) keeps every row on its
//!    branch, and the rows of a body with several contact points share that body's six
//!    columns L⁻ᵀX_b (one solve per column instead of per row, 6 × 6 blocks instead of a dot
//!    per pair of rows); projected Gauss–Seidel ([`pgs`]) finds the impulses λ (Coulomb friction disk,
//!    Baumgarte-stabilized penetration, warm-started from the previous step); joints that the
//!    impulses push over a bound get their rows and the impulses are solved again;
//! 4. ν ← ν_free + H⁻¹Jᵀλ, then q ← q + dt q̇ and the base pose from (ω, v).
//!
//! The generalized velocity is ν = [ω, v, q̇]: the pelvis angular velocity and the velocity of
//! the pelvis origin, both in world axes, then the joint rates in DoF order (DoF 5 + b moves body
//! b, parents before children).

// Index loops over DoFs read as the equations they implement.
#![allow(clippy::needless_range_loop)]

pub mod contact;
pub mod dispatch;
pub mod factor;
pub mod pgs;
pub mod spatial;

use nalgebra::{Isometry3, Matrix3, Unit, UnitQuaternion, Vector3};
use vms_robot::{Robot, G1_DOF};

use crate::bodies::BodyTree;
use crate::world_config::{WorldConfig, PHYSICS_DT};
use contact::{ground_contacts, GroundContact};
use factor::{TreeFactor, NV, ROOT};
use pgs::Problem;
use spatial::{Inertia, Spatial};

/// Contact points up to this far above the ground enter the solver [m].
pub const CONTACT_MARGIN: f64 = 0.01;
/// Penetration left uncorrected [m].
pub const PENETRATION_SLOP: f64 = 5e-4;
/// Fraction of the penetration (beyond the slop) removed per step (Baumgarte β).
pub const BAUMGARTE: f64 = 0.2;
/// PGS stops when no impulse changes by more than this [N s].
pub const IMPULSE_TOLERANCE: f64 = 1e-6;
/// Most solves per step when joints cross their limits under the other impulses.
const LIMIT_PASSES: usize = 3;
/// Warm-start keys of limit rows start here (contact keys are collider · 8 + feature).
const LIMIT_KEY: u32 = 1 << 20;

/// One contact point with its body and warm-start key.
#[derive(Debug, Clone, Copy)]
struct ContactPoint {
    contact: GroundContact,
    body: usize,
    key: u32,
}

/// One impulse row: its Jacobian is y = L⁻ᵀJᵀ = Y_g f (the columns of its group combined by f).
#[derive(Debug, Clone, Copy)]
struct Row {
    group: usize,
    f: [f64; 6],
    key: u32,
}

/// Impulse rows whose Jacobians share columns. Every row of a contact point on body b pushes
/// along d at p: Jᵀ = X_b (p × d, d), with X_b the Jᵀ of the six unit spatial forces on b; so a
/// body with several points has Y_b = L⁻ᵀX_b solved once (six columns) and each row is y = Y_b f,
/// and its Delassus blocks are fᵣᵀ (Y_bᵀY_c) f_c (6 × 6 products instead of one dot per pair of
/// rows). A body with one point, and each joint limit, keeps its rows as its columns.
#[derive(Debug, Clone, Copy)]
struct Group {
    /// The columns of Y_g = L⁻ᵀX_g (the first `k`).
    y: [[f64; NV]; 6],
    /// Each column's velocity X_gᵀ ν_free.
    v: [f64; 6],
    k: usize,
}

impl Group {
    const EMPTY: Group = Group {
        y: [[0.0; NV]; 6],
        v: [0.0; 6],
        k: 0,
    };

    /// Adds the column Jᵀ = x (zero outside the ancestors of DoF `from`): its velocity x·ν_free
    /// and L⁻ᵀx. Returns its index.
    #[inline(always)]
    fn push(
        &mut self,
        factor: &TreeFactor,
        mut x: [f64; NV],
        from: usize,
        nu_f: &[f64; NV],
    ) -> usize {
        let j = self.k;
        self.v[j] = dot(&x, nu_f);
        factor.solve_lt_from(&mut x, from);
        self.y[j] = x;
        self.k += 1;
        j
    }
}

/// The G1 stepped by the articulated engine.
pub struct ArticulatedWorld {
    tree: BodyTree,
    /// Mass m, centre of mass c and inertia Ī_c of each body in its frame (randomizable).
    mass: Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    /// Armature per DoF (0 for the base) [kg m²].
    armature: [f64; NV],
    /// Joint limits per DoF [rad].
    limits: [(f64, f64); NV],
    joint_limits: bool,
    friction: f64,
    restitution: f64,
    sweeps: usize,
    /// Parent body of each body (`ROOT` for the pelvis).
    parent: Vec<usize>,
    // State.
    root: Isometry3<f64>,
    /// Joint positions per DoF (the first six unused) [rad].
    q: [f64; NV],
    /// ν = [ω, v, q̇].
    nu: [f64; NV],
    /// Generalized joint forces τ for the next step [N m].
    tau: [f64; NV],
    /// External wrench on the pelvis for the next step only, about the pelvis origin in world
    /// axes: [τ (N m); F (N)] (the assistive root wrench).
    root_wrench: [f64; 6],
    /// World pose of each body.
    poses: Vec<Isometry3<f64>>,
    // Per-step buffers.
    s: Vec<Spatial>,
    vel: Vec<Spatial>,
    acc: Vec<Spatial>,
    force: Vec<Spatial>,
    inertia: Vec<Inertia>,
    composite: Vec<Inertia>,
    factor: TreeFactor,
    points: Vec<ContactPoint>,
    scratch: Vec<GroundContact>,
    rows: Vec<Row>,
    groups: Vec<Group>,
    /// Contact points per body this step, and the group of a body's basis columns.
    body_points: Vec<usize>,
    body_group: Vec<usize>,
    /// Σ fᵣ λᵣ per group (the impulse on each group's columns).
    group_impulse: Vec<[f64; 6]>,
    /// Row indices ordered by group, where each group's start, and a cursor per group.
    group_order: Vec<usize>,
    group_start: Vec<usize>,
    group_next: Vec<usize>,
    problem: Problem,
    lambda: Vec<f64>,
    warm: Vec<(u32, f64)>,
    /// PGS sweeps of the last step.
    pub last_sweeps: usize,
    /// Total ground reaction force of the last step [N] (Σ contact impulses / dt).
    pub ground_force: Vector3<f64>,
}

/// DoF index of the joint that moves body b ≥ 1.
fn dof(b: usize) -> usize {
    5 + b
}

impl ArticulatedWorld {
    pub fn new(robot: &Robot, config: &WorldConfig) -> ArticulatedWorld {
        let tree = BodyTree::new(robot);
        let nb = tree.bodies.len();
        assert_eq!(nb, G1_DOF + 1, "one body per joint plus the pelvis");
        let parent: Vec<usize> = tree
            .bodies
            .iter()
            .map(|b| b.parent.unwrap_or(ROOT))
            .collect();
        let mut dof_parent = [ROOT; NV];
        for (d, p) in dof_parent.iter_mut().enumerate().take(6).skip(1) {
            *p = d - 1;
        }
        for b in 1..nb {
            dof_parent[dof(b)] = if parent[b] == 0 { 5 } else { dof(parent[b]) };
        }
        let mut limits = [(f64::NEG_INFINITY, f64::INFINITY); NV];
        let mut armature = [0.0; NV];
        for i in 0..G1_DOF {
            let b = tree.joint_body[i];
            let j = robot.model.dof_joint(i);
            limits[dof(b)] = (j.limit.lower, j.limit.upper);
            armature[dof(b)] = robot.config.joint[i].armature;
        }
        let mass = tree
            .bodies
            .iter()
            .map(|b| (b.mass, b.com, b.inertia))
            .collect();
        let mut w = ArticulatedWorld {
            mass,
            armature,
            limits,
            joint_limits: config.joint_limits,
            friction: config.friction,
            restitution: config.restitution,
            sweeps: config.pgs_sweeps.max(1),
            parent,
            root: Isometry3::translation(0.0, 0.0, robot.config.root_init_height),
            q: [0.0; NV],
            nu: [0.0; NV],
            tau: [0.0; NV],
            root_wrench: [0.0; 6],
            poses: vec![Isometry3::identity(); nb],
            s: vec![Spatial::ZERO; nb],
            vel: vec![Spatial::ZERO; nb],
            acc: vec![Spatial::ZERO; nb],
            force: vec![Spatial::ZERO; nb],
            inertia: vec![Inertia::ZERO; nb],
            composite: vec![Inertia::ZERO; nb],
            factor: TreeFactor::new(dof_parent),
            points: Vec::with_capacity(64),
            scratch: Vec::with_capacity(16),
            rows: Vec::with_capacity(96),
            groups: Vec::with_capacity(32),
            body_points: vec![0; nb],
            body_group: vec![usize::MAX; nb],
            group_impulse: Vec::with_capacity(32),
            group_order: Vec::with_capacity(96),
            group_start: Vec::with_capacity(33),
            group_next: Vec::with_capacity(32),
            problem: Problem::default(),
            lambda: Vec::with_capacity(96),
            warm: Vec::with_capacity(96),
            last_sweeps: 0,
            ground_force: Vector3::zeros(),
            tree,
        };
        let rest = robot.default_pose();
        let root = w.root;
        w.set_state(&root, &rest, &[0.0; 6], &[0.0; G1_DOF]);
        w
    }

    /// The simulated bodies.
    pub fn tree(&self) -> &BodyTree {
        &self.tree
    }

    /// Sets the per-joint armature (reflected rotor inertia) [kg m²].
    pub fn set_armature(&mut self, armature: &[f64]) {
        for (i, &a) in armature.iter().enumerate().take(G1_DOF) {
            self.armature[dof(self.tree.joint_body[i])] = a;
        }
    }

    pub fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
    }

    /// Adds `delta` [kg] to the pelvis (base) mass, scaling its inertia with it.
    pub fn set_base_mass_offset(&mut self, delta: f64) {
        self.mass[0] = self.tree.base_mass_with_offset(delta);
    }

    /// Joint positions q [rad] and velocities q̇ [rad/s] in the 23-DoF order.
    pub fn joint_state(&self) -> ([f64; G1_DOF], [f64; G1_DOF]) {
        let jb = &self.tree.joint_body;
        (
            std::array::from_fn(|i| self.q[dof(jb[i])]),
            std::array::from_fn(|i| self.nu[dof(jb[i])]),
        )
    }

    /// Pelvis-origin linear velocity v and angular velocity ω, world frame.
    pub fn root_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        (
            Vector3::new(self.nu[3], self.nu[4], self.nu[5]),
            Vector3::new(self.nu[0], self.nu[1], self.nu[2]),
        )
    }

    /// Adds Δv to the root (pelvis-origin) linear velocity and Δω to its angular velocity
    /// (world frame; a push).
    pub fn push_root(&mut self, dv: Vector3<f64>, dw: Vector3<f64>) {
        for k in 0..3 {
            self.nu[k] += dw[k];
            self.nu[3 + k] += dv[k];
        }
    }

    /// Sets root pose, joint positions q, root twist [v; ω] (world, pelvis origin) and q̇.
    pub fn set_state(
        &mut self,
        root: &Isometry3<f64>,
        q: &[f64; G1_DOF],
        root_vel: &[f64; 6],
        qd: &[f64; G1_DOF],
    ) {
        self.root = *root;
        self.nu = [0.0; NV];
        self.nu[..3].copy_from_slice(&root_vel[3..]);
        self.nu[3..6].copy_from_slice(&root_vel[..3]);
        for i in 0..G1_DOF {
            let d = dof(self.tree.joint_body[i]);
            self.q[d] = q[i];
            self.nu[d] = qd[i];
        }
        self.warm.clear();
        self.kinematics();
    }

    pub fn root_pose(&self) -> Isometry3<f64> {
        self.root
    }

    /// World pose of simulated body `b`.
    pub fn body_pose(&self, b: usize) -> Isometry3<f64> {
        self.poses[b]
    }

    /// Joint torques τ [N m] (23-DoF order) for the next step.
    pub fn apply_joint_torques(&mut self, tau: &[f64; G1_DOF]) {
        for (i, &t) in tau.iter().enumerate() {
            self.tau[dof(self.tree.joint_body[i])] = t;
        }
    }

    /// An external force F [N] and torque τ [N m] on the pelvis, about its origin, world axes,
    /// for the next step only (the assistive root wrench).
    pub fn apply_root_wrench(&mut self, force: Vector3<f64>, torque: Vector3<f64>) {
        self.root_wrench[..3].copy_from_slice(torque.as_slice());
        self.root_wrench[3..].copy_from_slice(force.as_slice());
    }

    /// Linear momentum p [kg m/s], angular momentum L about the centre of mass [kg m²/s] and
    /// kinetic energy T [J] of the whole robot, summed body by body from the poses and ν
    /// (independent of H and C: the invariants the dynamics must keep in free flight).
    pub fn momentum(&self) -> (Vector3<f64>, Vector3<f64>, f64) {
        let nb = self.poses.len();
        let p0 = self.root.translation.vector;
        let mut vel = vec![Spatial::ZERO; nb];
        let mut total = Spatial::ZERO;
        let (mut mass, mut mc, mut energy) = (0.0, Vector3::zeros(), 0.0);
        for b in 0..nb {
            let pose = &self.poses[b];
            let r = pose.rotation.to_rotation_matrix();
            let o = pose.translation.vector - p0;
            vel[b] = if b == 0 {
                Spatial::new(
                    Vector3::new(self.nu[0], self.nu[1], self.nu[2]),
                    Vector3::new(self.nu[3], self.nu[4], self.nu[5]),
                )
            } else {
                let s = Spatial::revolute(&(r * self.tree.bodies[b].axis), &o);
                vel[self.parent[b]] + s.scale(self.nu[dof(b)])
            };
            let (m, com, ic) = &self.mass[b];
            let c = o + r * com;
            let inertia = Inertia::body(*m, &c, &(r.matrix() * ic * r.matrix().transpose()));
            let h = inertia.apply(&vel[b]);
            energy += 0.5 * vel[b].dot(&h);
            total += h;
            mass += m;
            mc += c * *m;
        }
        // Moment about the centre of mass: L_c = L_O − c × p.
        let c = mc / mass;
        (total.lin, total.ang - c.cross(&total.lin), energy)
    }

    /// Body poses from the root pose and q.
    #[inline(always)]
    fn kinematics(&mut self) {
        self.poses[0] = self.root;
        for b in 1..self.poses.len() {
            let body = &self.tree.bodies[b];
            let turn =
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(body.axis), self.q[dof(b)]);
            self.poses[b] = self.poses[self.parent[b]] * body.joint_origin * turn;
        }
    }

    /// Jᵀ of a unit force `f` on body b: the base part is f itself, joint k on b's branch gets
    /// S_kᵀ f.
    #[inline(always)]
    fn jacobian_column(&self, b: usize, f: &Spatial) -> [f64; NV] {
        let mut x = [0.0; NV];
        x[..3].copy_from_slice(f.ang.as_slice());
        x[3..6].copy_from_slice(f.lin.as_slice());
        let mut k = b;
        while k != 0 {
            x[dof(k)] = self.s[k].dot(f);
            k = self.parent[k];
        }
        x
    }

    /// Advances the physics by one step (dt = 5 ms): the velocity update, then the positions.
    ///
    /// On a CPU with AVX2 + FMA (detected at run time) the step runs its AVX2 build, with the
    /// same results.
    pub fn step(&mut self) {
        dispatch::step(self);
    }

    /// ν ← ν_free + H⁻¹Jᵀλ at the current configuration (the first half of [`Self::step`]).
    #[inline(always)]
    fn advance_velocity(&mut self) {
        let dt = PHYSICS_DT;
        let nb = self.poses.len();
        let p0 = self.root.translation.vector;
        // Motion subspaces S and spatial inertias about the pelvis origin, world axes.
        for b in 0..nb {
            let pose = &self.poses[b];
            let r = pose.rotation.to_rotation_matrix();
            let o = pose.translation.vector - p0;
            let (m, com, ic) = &self.mass[b];
            let c = o + r * com;
            let icw = r.matrix() * ic * r.matrix().transpose();
            self.inertia[b] = Inertia::body(*m, &c, &icw);
            if b > 0 {
                self.s[b] = Spatial::revolute(&(r * self.tree.bodies[b].axis), &o);
            }
        }
        // Recursive Newton–Euler with q̈ = 0 and the base accelerating at −g: C(q, ν).
        let nu = &self.nu;
        self.vel[0] = Spatial::new(
            Vector3::new(nu[0], nu[1], nu[2]),
            Vector3::new(nu[3], nu[4], nu[5]),
        );
        self.acc[0] = Spatial::new(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.81));
        for b in 1..nb {
            let p = self.parent[b];
            let sq = self.s[b].scale(nu[dof(b)]);
            self.vel[b] = self.vel[p] + sq;
            self.acc[b] = self.acc[p] + self.vel[b].cross_motion(&sq);
        }
        for b in 0..nb {
            let iv = self.inertia[b].apply(&self.vel[b]);
            self.force[b] = self.inertia[b].apply(&self.acc[b]) + self.vel[b].cross_force(&iv);
        }
        for b in (1..nb).rev() {
            let f = self.force[b];
            self.force[self.parent[b]] += f;
        }
        // Free acceleration: rhs = τ − C.
        let mut rhs = [0.0; NV];
        rhs[..3].copy_from_slice((-self.force[0].ang).as_slice());
        rhs[3..6].copy_from_slice((-self.force[0].lin).as_slice());
        // The base rows are the wrench about the pelvis origin: an external one adds to them.
        for k in 0..6 {
            rhs[k] += self.root_wrench[k];
        }
        self.root_wrench = [0.0; 6];
        for b in 1..nb {
            rhs[dof(b)] = self.tau[dof(b)] - self.s[b].dot(&self.force[b]);
        }
        // Composite-rigid-body algorithm: H.
        self.composite.copy_from_slice(&self.inertia);
        for b in (1..nb).rev() {
            let c = self.composite[b];
            self.composite[self.parent[b]] += c;
        }
        let l = &mut self.factor.l;
        for k in 0..6 {
            let mut e = Spatial::ZERO;
            if k < 3 {
                e.ang[k] = 1.0;
            } else {
                e.lin[k - 3] = 1.0;
            }
            let col = self.composite[0].apply(&e);
            for r in k..6 {
                l[r][k] = if r < 3 { col.ang[r] } else { col.lin[r - 3] };
            }
        }
        for b in 1..nb {
            let i = dof(b);
            let f = self.composite[b].apply(&self.s[b]);
            l[i][i] = self.s[b].dot(&f) + self.armature[i];
            let mut k = self.parent[b];
            while k != 0 {
                l[i][dof(k)] = self.s[k].dot(&f);
                k = self.parent[k];
            }
            l[i][..3].copy_from_slice(f.ang.as_slice());
            l[i][3..6].copy_from_slice(f.lin.as_slice());
        }
        if self.factor.factor().is_err() {
            // Only a state that has already diverged (non-finite) gets here: keep it non-finite,
            // which the environment reads as a fall.
            self.nu = [f64::NAN; NV];
            return;
        }
        self.factor.solve(&mut rhs);
        let mut nu_f = self.nu;
        for d in 0..NV {
            nu_f[d] += dt * rhs[d];
        }
        // The pelvis origin moves: its acceleration is the spatial one plus ω × v.
        let w_cross_v = self.vel[0].ang.cross(&self.vel[0].lin);
        for k in 0..3 {
            nu_f[3 + k] += dt * w_cross_v[k];
        }
        let dnu = self.constraint_impulses(&nu_f);
        for d in 0..NV {
            self.nu[d] = nu_f[d] + dnu[d];
        }
    }

    /// q ← q + dt q̇ and the base pose from (ω, v) (the second half of [`Self::step`]).
    #[inline(always)]
    fn advance_position(&mut self) {
        let dt = PHYSICS_DT;
        for b in 1..self.poses.len() {
            self.q[dof(b)] += dt * self.nu[dof(b)];
        }
        let w = Vector3::new(self.nu[0], self.nu[1], self.nu[2]);
        let v = Vector3::new(self.nu[3], self.nu[4], self.nu[5]);
        self.root.translation.vector += v * dt;
        let rot = UnitQuaternion::from_scaled_axis(w * dt) * self.root.rotation;
        self.root.rotation = UnitQuaternion::new_normalize(rot.into_inner());
        self.kinematics();
    }

    /// Contacts and limits as impulse rows, solved by PGS: returns H⁻¹Jᵀλ.
    #[inline(always)]
    fn constraint_impulses(&mut self, nu_f: &[f64; NV]) -> [f64; NV] {
        let dt = PHYSICS_DT;
        let p0 = self.root.translation.vector;
        self.points.clear();
        for (ci, col) in self.tree.colliders.iter().enumerate() {
            let pose = self.poses[col.body] * col.pose;
            self.scratch.clear();
            ground_contacts(&col.shape, &pose, CONTACT_MARGIN, &mut self.scratch);
            for c in &self.scratch {
                self.points.push(ContactPoint {
                    contact: *c,
                    body: col.body,
                    key: ci as u32 * 8 + c.feature as u32,
                });
            }
        }
        self.rows.clear();
        self.groups.clear();
        self.problem.clear();
        self.lambda.clear();
        self.body_points.fill(0);
        self.body_group.fill(usize::MAX);
        for p in &self.points {
            self.body_points[p.body] += 1;
        }
        let dirs = [Vector3::z(), Vector3::x(), Vector3::y()];
        for pi in 0..self.points.len() {
            let ContactPoint { contact, body, key } = self.points[pi];
            let at = contact.point - p0;
            let from = branch_end(body);
            // A body with several points: its six basis columns, once; else the point's rows.
            let basis = self.body_points[body] >= 2;
            let g = if basis && self.body_group[body] != usize::MAX {
                self.body_group[body]
            } else {
                let mut group = Group::EMPTY;
                if basis {
                    for i in 0..6 {
                        let mut e = [0.0; 6];
                        e[i] = 1.0;
                        let x = self.jacobian_column(body, &spatial_of(&e));
                        group.push(&self.factor, x, from, nu_f);
                    }
                    self.body_group[body] = self.groups.len();
                }
                self.groups.push(group);
                self.groups.len() - 1
            };
            for (k, dir) in dirs.iter().enumerate() {
                let force = Spatial::point_force(&at, dir);
                let f = if basis {
                    six_of(&force)
                } else {
                    let x = self.jacobian_column(body, &force);
                    let j = self.groups[g].push(&self.factor, x, from, nu_f);
                    let mut f = [0.0; 6];
                    f[j] = 1.0;
                    f
                };
                let w = dot6(&f, &self.groups[g].v);
                let b = if k == 0 {
                    let mut b = gap_target(contact.distance, dt);
                    if self.restitution > 0.0 && w < -0.5 {
                        b = b.max(-self.restitution * w);
                    }
                    b
                } else {
                    0.0
                };
                self.push_row(g, f, w, b, key * 4 + k as u32);
            }
            self.problem.mu.push(self.friction);
            self.problem.contacts += 1;
        }
        if self.joint_limits {
            self.add_limit_rows(nu_f, &[0.0; NV]);
        }
        self.ground_force = Vector3::zeros();
        self.last_sweeps = 0;
        let mut dnu = [0.0; NV];
        // Impulses on one joint move the others: a joint may cross its limit only once the
        // contacts and the other limits have acted. Such joints get their rows and the problem
        // is solved again (at most `LIMIT_PASSES` times).
        for pass in 0..LIMIT_PASSES {
            if self.rows.is_empty() {
                break;
            }
            dnu = self.solve_rows();
            if !self.joint_limits || pass + 1 == LIMIT_PASSES || !self.add_limit_rows(nu_f, &dnu) {
                break;
            }
        }
        self.warm.clear();
        for (row, &l) in self.rows.iter().zip(&self.lambda) {
            self.warm.push((row.key, l));
        }
        for c in 0..self.problem.contacts {
            let l = &self.lambda[3 * c..3 * c + 3];
            self.ground_force += Vector3::new(l[1], l[2], l[0]) / dt;
        }
        dnu
    }

    /// Adds a row for each joint bound not yet in the problem that q would cross with the
    /// velocity ν_free + Δν. Returns whether any was added.
    #[inline(always)]
    fn add_limit_rows(&mut self, nu_f: &[f64; NV], dnu: &[f64; NV]) -> bool {
        let dt = PHYSICS_DT;
        let mut added = false;
        for b in 1..self.poses.len() {
            let d = dof(b);
            let (lo, hi) = self.limits[d];
            let (q, qd) = (self.q[d], nu_f[d] + dnu[d]);
            for (side, gap, sign) in [(0u32, q - lo, 1.0), (1, hi - q, -1.0)] {
                let key = LIMIT_KEY + 2 * d as u32 + side;
                if gap + dt * sign * qd < 0.0 && !self.rows.iter().any(|r| r.key == key) {
                    let mut x = [0.0; NV];
                    x[d] = sign;
                    let mut group = Group::EMPTY;
                    group.push(&self.factor, x, d, nu_f);
                    let w = group.v[0];
                    self.groups.push(group);
                    let mut f = [0.0; 6];
                    f[0] = 1.0;
                    self.push_row(self.groups.len() - 1, f, w, gap_target(gap, dt), key);
                    added = true;
                }
            }
        }
        added
    }

    /// Builds A = YᵀY for the current rows (block by block: A_rc = fᵣᵀ (Y_gᵀY_h) f_c for r in
    /// group g, c in group h), warm-starts λ and runs PGS: returns H⁻¹Jᵀλ.
    #[inline(always)]
    fn solve_rows(&mut self) -> [f64; NV] {
        let n = self.rows.len();
        self.problem.n = n;
        // Every entry is written below: grow the storage, never clear it.
        if self.problem.a.len() < n * n {
            self.problem.a.resize(n * n, 0.0);
        }
        // The rows of each group, in row order: group g's are order[start[g]..start[g + 1]].
        let ng = self.groups.len();
        self.group_start.clear();
        self.group_start.resize(ng + 1, 0);
        for row in &self.rows {
            self.group_start[row.group + 1] += 1;
        }
        for g in 0..ng {
            self.group_start[g + 1] += self.group_start[g];
        }
        self.group_order.resize(n, 0);
        self.group_next.clear();
        self.group_next.extend_from_slice(&self.group_start[..ng]);
        for (r, row) in self.rows.iter().enumerate() {
            let slot = &mut self.group_next[row.group];
            self.group_order[*slot] = r;
            *slot += 1;
        }
        let (groups, order, start) = (&self.groups, &self.group_order, &self.group_start);
        for g in 0..ng {
            for h in g..ng {
                let (yg, yh) = (&groups[g], &groups[h]);
                let mut m = [[0.0; 6]; 6];
                for i in 0..yg.k {
                    for j in 0..yh.k {
                        m[i][j] = if g == h && j < i {
                            m[j][i]
                        } else {
                            dot(&yg.y[i], &yh.y[j])
                        };
                    }
                }
                for &c in &order[start[h]..start[h + 1]] {
                    let fc = &self.rows[c].f;
                    let mut t = [0.0; 6];
                    for i in 0..yg.k {
                        t[i] = dot6(&m[i], fc);
                    }
                    for &r in &order[start[g]..start[g + 1]] {
                        if g == h && r > c {
                            break;
                        }
                        let a = dot6(&self.rows[r].f, &t);
                        self.problem.a[r * n + c] = a;
                        self.problem.a[c * n + r] = a;
                    }
                }
            }
        }
        for r in 0..n {
            self.problem.a[r * n + r] *= 1.0 + 1e-9;
            self.problem.a[r * n + r] += 1e-12;
        }
        // Warm start: this step's earlier pass, else the previous step's impulse of the same
        // feature, else 0.
        let solved = self.lambda.len().min(n);
        for r in solved..n {
            let key = self.rows[r].key;
            let l = self
                .warm
                .iter()
                .find(|(k, _)| *k == key)
                .map_or(0.0, |(_, l)| *l);
            self.lambda.push(l);
        }
        self.last_sweeps += self
            .problem
            .solve(&mut self.lambda, self.sweeps, IMPULSE_TOLERANCE);
        // z = Σ_g Y_g (Σ_{r ∈ g} fᵣ λᵣ).
        self.group_impulse.clear();
        self.group_impulse.resize(self.groups.len(), [0.0; 6]);
        for (row, &l) in self.rows.iter().zip(&self.lambda) {
            if l != 0.0 {
                let imp = &mut self.group_impulse[row.group];
                for i in 0..6 {
                    imp[i] += row.f[i] * l;
                }
            }
        }
        let mut z = [0.0; NV];
        for (group, imp) in self.groups.iter().zip(&self.group_impulse) {
            for i in 0..group.k {
                if imp[i] != 0.0 {
                    for d in 0..NV {
                        z[d] += group.y[i][d] * imp[i];
                    }
                }
            }
        }
        self.factor.solve_l(&mut z);
        z
    }

    /// Adds one impulse row y = Y_g f of group g.
    #[inline(always)]
    fn push_row(&mut self, group: usize, f: [f64; 6], w: f64, b: f64, key: u32) {
        self.rows.push(Row { group, f, key });
        self.problem.w.push(w);
        self.problem.b.push(b);
    }
}

/// The last DoF of body b's branch (its own joint; the base's for the pelvis).
#[inline(always)]
fn branch_end(body: usize) -> usize {
    if body == 0 {
        5
    } else {
        dof(body)
    }
}

/// A spatial vector as [ang; lin].
#[inline(always)]
fn six_of(s: &Spatial) -> [f64; 6] {
    [s.ang.x, s.ang.y, s.ang.z, s.lin.x, s.lin.y, s.lin.z]
}

/// [ang; lin] as a spatial vector.
#[inline(always)]
fn spatial_of(e: &[f64; 6]) -> Spatial {
    Spatial::new(
        Vector3::new(e[0], e[1], e[2]),
        Vector3::new(e[3], e[4], e[5]),
    )
}

#[inline(always)]
fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Lower bound of the closing velocity of a gap φ: a positive gap may close within the step, a
/// penetration beyond the slop is pushed out at β per step.
#[inline(always)]
fn gap_target(gap: f64, dt: f64) -> f64 {
    if gap >= 0.0 {
        -gap / dt
    } else {
        BAUMGARTE * (-gap - PENETRATION_SLOP).max(0.0) / dt
    }
}

/// a·b in four interleaved partial sums (independent chains instead of one of NV additions).
#[inline(always)]
fn dot(a: &[f64; NV], b: &[f64; NV]) -> f64 {
    let mut s = [0.0; 4];
    for (a, b) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for k in 0..4 {
            s[k] += a[k] * b[k];
        }
    }
    let tail: f64 = a[NV - NV % 4..]
        .iter()
        .zip(&b[NV - NV % 4..])
        .map(|(x, y)| x * y)
        .sum();
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    /// Every entry of the grouped Delassus matrix against the row-by-row product: each row's Jᵀ
    /// built from its own point force (or limit), solved alone, dotted with every other row's.
    #[test]
    fn grouped_delassus_equals_the_row_by_row_product() {
        let robot = Robot::g1();
        let mut w = ArticulatedWorld::new(robot, &WorldConfig::default());
        // Dropped on its side: the feet land with several points, other bodies with one.
        let root = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.45),
            UnitQuaternion::from_euler_angles(1.2, 0.2, 0.0),
        );
        w.set_state(&root, &robot.default_pose(), &[0.0; 6], &[0.0; G1_DOF]);
        let dirs = [Vector3::z(), Vector3::x(), Vector3::y()];
        let (mut basis, mut single, mut limits) = (0, 0, 0);
        for _ in 0..400 {
            w.advance_velocity();
            let p0 = w.root.translation.vector;
            let ys: Vec<[f64; NV]> = w
                .rows
                .iter()
                .enumerate()
                .map(|(r, row)| {
                    let (mut x, from) = if row.key >= LIMIT_KEY {
                        let d = ((row.key - LIMIT_KEY) / 2) as usize;
                        let mut x = [0.0; NV];
                        x[d] = if (row.key - LIMIT_KEY).is_multiple_of(2) {
                            1.0
                        } else {
                            -1.0
                        };
                        (x, d)
                    } else {
                        let p = &w.points[r / 3];
                        let f = Spatial::point_force(&(p.contact.point - p0), &dirs[r % 3]);
                        (w.jacobian_column(p.body, &f), branch_end(p.body))
                    };
                    w.factor.solve_lt_from(&mut x, from);
                    x
                })
                .collect();
            let n = ys.len();
            let scale = (0..n).map(|r| w.problem.a[r * n + r]).fold(0.0, f64::max);
            for r in 0..n {
                for c in 0..n {
                    let mut want: f64 = ys[r].iter().zip(&ys[c]).map(|(a, b)| a * b).sum();
                    if r == c {
                        want = want * (1.0 + 1e-9) + 1e-12;
                    }
                    let got = w.problem.a[r * n + c];
                    assert!(
                        (got - want).abs() <= 1e-10 * scale,
                        "A[{r}][{c}] = {got}, row by row {want} (n = {n})"
                    );
                }
            }
            basis += w.groups.iter().filter(|g| g.k == 6).count();
            single += w.groups.iter().filter(|g| g.k == 3).count();
            limits += w.rows.iter().filter(|r| r.key >= LIMIT_KEY).count();
            w.advance_position();
        }
        // The drop exercised both kinds of contact group and the limit rows.
        assert!(
            basis > 100 && single > 10 && limits > 10,
            "basis {basis}, single {single}, limits {limits}"
        );
    }
}
