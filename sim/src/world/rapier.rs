//! The rapier engine: the G1 as a rapier multibody (floating pelvis, 23 revolute joints with
//! limits and armature) over a ground plane, built from the merged bodies of [`BodyTree`].
//!
//! Self-collision is off (robot primitives collide with the ground only), as in the public G1
//! trackers' defaults for contact cost. Scalar type: f32 (`rapier3d`) by default, f64
//! (`rapier3d-f64`) with the `f64` feature; see ARCHITECTURE.md for the measurement behind the
//! default.

use crate::rapier::prelude::*;
use ::nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use vms_robot::{Robot, Shape, G1_DOF};

use super::{WorldConfig, PHYSICS_DT};
use crate::bodies::BodyTree;

/// One simulated G1 in rapier.
pub struct RapierWorld {
    pub world: PhysicsWorld,
    /// Body handle per simulated body; `bodies[0]` is the pelvis.
    pub bodies: Vec<RigidBodyHandle>,
    /// The simulated bodies the world was built from (joint bodies and axes, parents, the
    /// pelvis's mass properties).
    tree: BodyTree,
    /// The G1's multibody in the joint set.
    multibody: MultibodyIndex,
    /// Multibody link id of each joint's body.
    link_ids: [usize; G1_DOF],
    /// Index of each joint in the multibody's generalized coordinates.
    dof_ids: [usize; G1_DOF],
    /// The pelvis's external force and torque (about its centre of mass) for the next step.
    root_wrench: Option<(Vector, Vector)>,
}

fn v(x: &Vector3<f64>) -> Vector {
    Vector::new(x.x as Real, x.y as Real, x.z as Real)
}

fn pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation;
    Pose::from_parts(
        v(&p.translation.vector),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real),
    )
}

/// rapier mass properties from mass m, centre of mass c and inertia I about c (body frame).
fn mass_props(com: &Vector3<f64>, mass: f64, i: &Matrix3<f64>) -> MassProperties {
    // glam matrices are column-major: nalgebra's storage order.
    let cols: Vec<Real> = i.as_slice().iter().map(|&x| x as Real).collect();
    MassProperties::with_inertia_matrix(v(com), mass as Real, Matrix::from_cols_slice(&cols))
}

/// Rotation taking the x axis to `axis`.
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

impl RapierWorld {
    /// Builds the world with the robot at `root` in its default pose.
    pub fn new(robot: &Robot, config: &WorldConfig) -> RapierWorld {
        let model = &robot.model;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = PHYSICS_DT as Real;
        world.integration_parameters.num_solver_iterations = config.solver_iterations;
        let tree = BodyTree::new(robot);
        let nb = tree.bodies.len();
        let groups =
            InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
        let mut bodies = Vec::with_capacity(nb);
        let rest = robot.default_pose();
        let root = Isometry3::translation(0.0, 0.0, robot.config.root_init_height);
        let poses = vms_robot::forward_kinematics(model, &root, &rest).expect("23 joints");
        for body in &tree.bodies {
            let mprops = mass_props(&body.com, body.mass, &body.inertia);
            let rb = RigidBodyBuilder::dynamic()
                .pose(pose(&poses[body.link]))
                .additional_mass_properties(mprops)
                .can_sleep(false)
                .build();
            bodies.push(world.bodies.insert(rb));
        }
        for c in &tree.colliders {
            let builder = match &c.shape {
                Shape::Sphere { radius } => ColliderBuilder::ball(*radius as Real),
                Shape::Capsule { radius, length } => {
                    ColliderBuilder::capsule_z((*length * 0.5) as Real, *radius as Real)
                }
                Shape::Cylinder { radius, length } => {
                    ColliderBuilder::cylinder((*length * 0.5) as Real, *radius as Real)
                        .rotation(Vector::new(std::f64::consts::FRAC_PI_2 as Real, 0.0, 0.0))
                }
                Shape::Box { size } => ColliderBuilder::cuboid(
                    (size.x * 0.5) as Real,
                    (size.y * 0.5) as Real,
                    (size.z * 0.5) as Real,
                ),
                Shape::Mesh { .. } => continue,
            };
            let col = builder
                .position(pose(&c.pose))
                .density(0.0)
                .friction(config.friction as Real)
                .restitution(config.restitution as Real)
                .collision_groups(groups)
                .build();
            world
                .colliders
                .insert_with_parent(col, bodies[c.body], &mut world.bodies);
        }
        let ground = world.bodies.insert(RigidBodyBuilder::fixed().build());
        let gcol = ColliderBuilder::halfspace(crate::rapier::na::Unit::new_unchecked(Vector::Z))
            .friction(config.friction as Real)
            .restitution(config.restitution as Real)
            .collision_groups(InteractionGroups::new(
                Group::GROUP_2,
                Group::GROUP_1,
                InteractionTestMode::And,
            ))
            .build();
        world
            .colliders
            .insert_with_parent(gcol, ground, &mut world.bodies);
        // Revolute multibody joints, DoF along the joint frame's x axis (aligned to the URDF axis).
        for (i, &b) in tree.joint_body.iter().enumerate() {
            let j = model.dof_joint(i);
            let body = &tree.bodies[b];
            let pb = body.parent.expect("joint bodies have parents");
            let align = Isometry3::from_parts(::nalgebra::Translation3::identity(), x_to(&j.axis));
            let frame1 = body.joint_origin * align;
            let mut joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1(pose(&frame1))
                .local_frame2(pose(&align))
                .limits(
                    JointAxis::AngX,
                    [j.limit.lower as Real, j.limit.upper as Real],
                )
                .contacts_enabled(false)
                .build();
            if !config.joint_limits {
                joint.limit_axes = JointAxesMask::empty();
            }
            world
                .multibody_joints
                .insert(bodies[pb], bodies[b], joint, true)
                .expect("tree joint");
        }
        let multibody = world
            .multibody_joints
            .rigid_body_link(bodies[0])
            .expect("pelvis is in the multibody")
            .multibody;
        let mut g = RapierWorld {
            world,
            bodies,
            tree,
            multibody,
            link_ids: [0; G1_DOF],
            dof_ids: [0; G1_DOF],
            root_wrench: None,
        };
        let mbj = &g.world.multibody_joints;
        g.link_ids = std::array::from_fn(|i| {
            mbj.rigid_body_link(g.bodies[g.tree.joint_body[i]])
                .expect("link")
                .id
        });
        let mb = mbj.get_multibody(g.multibody).expect("multibody");
        g.dof_ids = std::array::from_fn(|i| mb.link(g.link_ids[i]).expect("link").assembly_id());
        g.set_armature(
            &robot
                .config
                .joint
                .iter()
                .map(|j| j.armature)
                .collect::<Vec<_>>(),
        );
        g
    }

    fn multibody(&self) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.multibody)
            .expect("multibody")
    }

    /// The multibody and the rigid bodies, borrowed together.
    fn multibody_and_bodies(&mut self) -> (&mut Multibody, &mut RigidBodySet) {
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .expect("multibody");
        (mb, &mut self.world.bodies)
    }

    /// Sets the per-joint armature (reflected rotor inertia) [kg m²].
    pub fn set_armature(&mut self, armature: &[f64]) {
        let dof_ids = self.dof_ids;
        let (mb, _) = self.multibody_and_bodies();
        let arm = mb.armature_mut();
        for (i, &d) in dof_ids.iter().enumerate() {
            arm[d] = armature[i] as Real;
        }
    }

    /// Joint positions q [rad] and velocities q̇ [rad/s].
    pub fn joint_state(&self) -> ([f64; G1_DOF], [f64; G1_DOF]) {
        let mb = self.multibody();
        let vel = mb.generalized_velocity();
        let q = std::array::from_fn(|i| {
            mb.link(self.link_ids[i]).expect("link").joint().coords()[3] as f64
        });
        let qd = std::array::from_fn(|i| vel[self.dof_ids[i]] as f64);
        (q, qd)
    }

    /// Sets the friction coefficient μ of every collider (robot and ground).
    pub fn set_friction(&mut self, mu: f64) {
        for (_, c) in self.world.colliders.iter_mut() {
            c.set_friction(mu as Real);
        }
    }

    /// Adds `delta` [kg] to the pelvis (base) mass, scaling its inertia with it.
    pub fn set_base_mass_offset(&mut self, delta: f64) {
        let (m, c, i) = self.tree.base_mass_with_offset(delta);
        let mprops = mass_props(&c, m, &i);
        self.world.bodies[self.bodies[0]].set_additional_mass_properties(mprops, true);
    }

    /// Raw root generalized velocity (debugging aid).
    pub fn root_generalized_velocity(&self) -> [f64; 6] {
        let g = self.multibody().generalized_velocity();
        std::array::from_fn(|i| g[i] as f64)
    }

    /// Root (pelvis-origin) linear velocity and angular velocity in the world, from the
    /// multibody's generalized velocity (its root part is the pelvis centre-of-mass twist).
    pub fn root_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        let g = self.multibody().generalized_velocity();
        let lin = Vector3::new(g[0] as f64, g[1] as f64, g[2] as f64);
        let ang = Vector3::new(g[3] as f64, g[4] as f64, g[5] as f64);
        let pose = self.root_pose();
        // v_origin = v_com + ω × (origin − com)
        (
            lin - ang.cross(&(pose.rotation * self.tree.bodies[0].com)),
            ang,
        )
    }

    /// Adds Δv to the root (pelvis-origin) linear velocity and Δω to its angular velocity
    /// (world frame; a push). The multibody's root velocity is the pelvis centre-of-mass twist:
    /// Δv_com = Δv + Δω × (com − origin).
    pub fn push_root(&mut self, dv: Vector3<f64>, dw: Vector3<f64>) {
        let r = self.root_pose().rotation * self.tree.bodies[0].com;
        let dv_com = dv + dw.cross(&r);
        let (mb, bodies) = self.multibody_and_bodies();
        let mut vel = mb.generalized_velocity_mut();
        for k in 0..3 {
            vel[k] += dv_com[k] as Real;
            vel[3 + k] += dw[k] as Real;
        }
        mb.update_rigid_bodies(bodies, false);
    }

    /// Sets the full state: root pose, joint positions q, root twist [v; ω] (world) and q̇.
    pub fn set_state(
        &mut self,
        root: &Isometry3<f64>,
        q: &[f64; G1_DOF],
        root_vel: &[f64; 6],
        qd: &[f64; G1_DOF],
    ) {
        // The root's generalized velocity is the pelvis body's centre-of-mass twist:
        // v_com = v_origin + ω × (com − origin).
        let w = Vector3::new(root_vel[3], root_vel[4], root_vel[5]);
        let v_com = Vector3::new(root_vel[0], root_vel[1], root_vel[2])
            + w.cross(&(root.rotation * self.tree.bodies[0].com));
        let root_vel = &[v_com.x, v_com.y, v_com.z, w.x, w.y, w.z];
        // The free root joint takes its pose from the pelvis body in `forward_kinematics(.., true)`.
        self.world.bodies[self.bodies[0]].set_position(pose(root), true);
        let (link_ids, dof_ids) = (self.link_ids, self.dof_ids);
        let (mb, bodies) = self.multibody_and_bodies();
        for i in 0..G1_DOF {
            let l = mb.link_mut(link_ids[i]).expect("link");
            let dq = q[i] as Real - l.joint.coords()[3];
            l.joint.apply_displacement(&[dq]);
        }
        {
            let mut vel = mb.generalized_velocity_mut();
            vel.fill(0.0);
            for k in 0..6 {
                vel[k] = root_vel[k] as Real;
            }
            for i in 0..G1_DOF {
                vel[dof_ids[i]] = qd[i] as Real;
            }
        }
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
    }

    /// Pelvis pose in the world.
    pub fn root_pose(&self) -> Isometry3<f64> {
        let p = self.world.bodies[self.bodies[0]].position();
        let t = p.translation;
        let r = p.rotation;
        Isometry3::from_parts(
            ::nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64),
            UnitQuaternion::new_normalize(::nalgebra::Quaternion::new(
                r.w as f64, r.x as f64, r.y as f64, r.z as f64,
            )),
        )
    }

    /// World pose of simulated body `b`.
    pub fn body_pose(&self, b: usize) -> Isometry3<f64> {
        let p = self.world.bodies[self.bodies[b]].position();
        let (t, r) = (p.translation, p.rotation);
        Isometry3::from_parts(
            ::nalgebra::Translation3::new(t.x as f64, t.y as f64, t.z as f64),
            UnitQuaternion::new_normalize(::nalgebra::Quaternion::new(
                r.w as f64, r.x as f64, r.y as f64, r.z as f64,
            )),
        )
    }

    /// The simulated bodies.
    pub fn tree(&self) -> &BodyTree {
        &self.tree
    }

    /// Applies joint torques τ [N m] for the next step: +τ about the joint axis on the child
    /// body and −τ on its parent (the generalized force τ on that joint alone).
    pub fn apply_joint_torques(&mut self, tau: &[f64; G1_DOF]) {
        for &h in &self.bodies {
            self.world.bodies[h].reset_torques(false);
        }
        for (i, &t_i) in tau.iter().enumerate() {
            let b = self.tree.joint_body[i];
            let body = &self.tree.bodies[b];
            let axis = self.body_pose(b).rotation * body.axis * t_i;
            let t = v(&axis);
            self.world.bodies[self.bodies[b]].add_torque(t, false);
            let pb = body.parent.expect("joint bodies have parents");
            self.world.bodies[self.bodies[pb]].add_torque(-t, false);
        }
    }

    /// An external force F [N] and torque τ [N m] on the pelvis, τ about its origin, world
    /// axes, for the next step only (the assistive root wrench). rapier applies forces at the
    /// centre of mass c: τ_c = τ + (o − c) × F.
    pub fn apply_root_wrench(&mut self, force: Vector3<f64>, torque: Vector3<f64>) {
        let root = self.root_pose();
        let arm = -(root.rotation * self.tree.bodies[0].com);
        self.root_wrench = Some((v(&force), v(&(torque + arm.cross(&force)))));
    }

    /// Advances the physics by one step (dt = 5 ms).
    pub fn step(&mut self) {
        let wrench = self.root_wrench.take();
        if let Some((f, t)) = wrench {
            let rb = &mut self.world.bodies[self.bodies[0]];
            rb.add_force(f, true);
            rb.add_torque(t, true);
        }
        self.world.step();
        if let Some((_, t)) = wrench {
            // The pelvis also carries the joints' reaction torques: take back only the wrench.
            let rb = &mut self.world.bodies[self.bodies[0]];
            rb.reset_forces(false);
            rb.add_torque(-t, false);
        }
    }
}
