//! `vms robot show` and `vms robot fk`.

use std::io::{BufRead, Write};

use anyhow::{bail, Context};
use clap::Subcommand;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::Deserialize;
use serde_json::{json, Map, Value};
use vms_robot::{forward_kinematics_into, Robot, Shape, G1_DOF};

#[derive(Subcommand)]
pub enum RobotCmd {
    /// Links, joints (order, limits, gains), total mass, keybodies.
    Show {
        #[arg(long)]
        json: bool,
    },
    /// Forward kinematics: JSON lines on stdin `{"root_pos":[3],"root_quat_xyzw":[4],"q":[23]}`,
    /// one JSON line out per input `{"bodies":{"<name>":{"pos":[3],"quat_xyzw":[4]},…}}`.
    Fk,
}

pub fn run(cmd: RobotCmd) -> anyhow::Result<()> {
    match cmd {
        RobotCmd::Show { json } => show(json),
        RobotCmd::Fk => fk(),
    }
}

fn shape_json(s: &Shape) -> Value {
    match s {
        Shape::Sphere { radius } => json!({"sphere": {"radius": radius}}),
        Shape::Capsule { radius, length } => {
            json!({"capsule": {"radius": radius, "length": length}})
        }
        Shape::Cylinder { radius, length } => {
            json!({"cylinder": {"radius": radius, "length": length}})
        }
        Shape::Box { size } => json!({"box": {"size": [size.x, size.y, size.z]}}),
        Shape::Mesh { filename } => json!({"mesh": filename}),
    }
}

fn show(as_json: bool) -> anyhow::Result<()> {
    let robot = Robot::g1();
    let m = &robot.model;
    let default = robot.default_pose();
    let joints: Vec<Value> = (0..G1_DOF)
        .map(|i| {
            let j = m.dof_joint(i);
            let a = &robot.config.joint[i];
            json!({
                "index": i, "name": j.name, "parent": m.links[j.parent].name, "child": m.links[j.child].name,
                "axis": [j.axis.x, j.axis.y, j.axis.z],
                "lower": j.limit.lower, "upper": j.limit.upper, "effort": j.limit.effort, "velocity": j.limit.velocity,
                "default_pos": default[i], "kp": a.kp, "kd": a.kd, "armature": a.armature,
            })
        })
        .collect();
    let links: Vec<Value> = m
        .links
        .iter()
        .map(|l| {
            json!({
                "name": l.name, "mass": l.inertial.mass, "com": [l.inertial.com.x, l.inertial.com.y, l.inertial.com.z],
                "collisions": l.collisions.iter().map(|c| shape_json(&c.shape)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let keybodies: Vec<Value> = robot
        .keybodies
        .iter()
        .map(|k| json!({"name": k.name, "link": m.links[k.link].name}))
        .collect();
    if as_json {
        let v = json!({
            "name": m.name, "dof": G1_DOF, "total_mass": m.total_mass(), "action_scale": robot.config.action_scale,
            "joints": joints, "links": links, "keybodies": keybodies,
            "feet": [m.links[robot.feet[0]].name, m.links[robot.feet[1]].name],
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{}: {} links, {} controlled joints, total mass {:.3} kg, action scale {}",
        m.name,
        m.links.len(),
        G1_DOF,
        m.total_mass(),
        robot.config.action_scale
    );
    println!(
        "\n{:>2}  {:<28} {:>8} {:>8} {:>6} {:>5} {:>7} {:>6} {:>5} {:>9}",
        "#", "joint", "lower", "upper", "effort", "vel", "default", "kp", "kd", "armature"
    );
    #[allow(clippy::needless_range_loop)]
    for i in 0..G1_DOF {
        let j = m.dof_joint(i);
        let a = &robot.config.joint[i];
        println!(
            "{:>2}  {:<28} {:>8.4} {:>8.4} {:>6} {:>5} {:>7.2} {:>6} {:>5} {:>9.6}",
            i,
            j.name,
            j.limit.lower,
            j.limit.upper,
            j.limit.effort,
            j.limit.velocity,
            default[i],
            a.kp,
            a.kd,
            a.armature
        );
    }
    println!("\nlinks:");
    for l in &m.links {
        println!(
            "  {:<28} {:>8.4} kg  {} collision primitive(s)",
            l.name,
            l.inertial.mass,
            l.collisions.len()
        );
    }
    println!(
        "\nkeybodies: {}",
        robot
            .keybodies
            .iter()
            .map(|k| format!("{} ({})", k.name, m.links[k.link].name))
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

#[derive(Deserialize)]
struct FkInput {
    root_pos: [f64; 3],
    root_quat_xyzw: [f64; 4],
    q: Vec<f64>,
}

fn fk() -> anyhow::Result<()> {
    let robot = Robot::g1();
    let m = &robot.model;
    let mut poses = vec![Isometry3::identity(); m.links.len()];
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for (n, line) in stdin.lock().lines().enumerate() {
        let line = line.context("reading stdin")?;
        if line.trim().is_empty() {
            continue;
        }
        let input: FkInput = serde_json::from_str(&line).with_context(|| format!("stdin line {}: expected {{\"root_pos\":[x,y,z],\"root_quat_xyzw\":[x,y,z,w],\"q\":[23 angles]}}", n + 1))?;
        if input.q.len() != G1_DOF {
            bail!(
                "stdin line {}: field q: expected {G1_DOF} joint angles, found {}",
                n + 1,
                input.q.len()
            );
        }
        let [x, y, z, w] = input.root_quat_xyzw;
        let quat = Quaternion::new(w, x, y, z);
        if quat.norm().partial_cmp(&1e-6) != Some(std::cmp::Ordering::Greater)
            || input
                .root_pos
                .iter()
                .chain(&input.q)
                .any(|v| !v.is_finite())
        {
            bail!("stdin line {}: non-finite value or zero quaternion", n + 1);
        }
        let root = Isometry3::from_parts(
            Translation3::new(input.root_pos[0], input.root_pos[1], input.root_pos[2]),
            UnitQuaternion::from_quaternion(quat),
        );
        forward_kinematics_into(m, &root, &input.q, &mut poses)?;
        let body = |p: &Isometry3<f64>| json!({"pos": [p.translation.x, p.translation.y, p.translation.z], "quat_xyzw": [p.rotation.i, p.rotation.j, p.rotation.k, p.rotation.w]});
        let mut bodies = Map::new();
        for (l, p) in m.links.iter().zip(&poses) {
            bodies.insert(l.name.clone(), body(p));
        }
        for k in &robot.keybodies {
            bodies.insert(k.name.clone(), body(&poses[k.link]));
        }
        writeln!(out, "{}", json!({ "bodies": bodies }))?;
    }
    Ok(())
}
