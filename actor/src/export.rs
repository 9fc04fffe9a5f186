//! `vms export --onnx`: a checkpoint's policy as an ONNX file a robot runtime can run alone —
//! the graph from `vms_policy::onnx` (normalization inside), and `metadata_props` with
//! everything the runtime needs to build the observation and apply the action:
//!
//! | key | value |
//! |---|---|
//! | `vms.policy_kind` | `teacher` (the student: `student`) |
//! | `vms.policy_version`, `vms.training_step` | the checkpoint's |
//! | `vms.observation` | `teacher`, `teacher+history` or `student`: which layout the input follows (`teacher+history`: the teacher layout, then the student state's K-step history) |
//! | `vms.obs_layout` | JSON: the layouts (`teacher_state`, `teacher_goal`, `student_state`, `student_goal`), each a list of `{name, offset, dim}`, with `horizon`, `history`, `keybodies` |
//! | `vms.obs_layout_hash` | the layout hash checkpoints and chunks carry |
//! | `vms.obs_dim`, `vms.action_dim` | input and output widths |
//! | `vms.encoder` | JSON, with a history encoder only: `history_offset`, `history_dim` (where its K·F history is in the input), `steps`, `features`, `latent`, `channels`, `kernel`, `stride` |
//! | `vms.joint_names` | JSON list, the 23-DoF order of actions and joint observations |
//! | `vms.default_pos` | JSON list [rad] (q* = default_pos + action_scale · a) |
//! | `vms.action_scale` | JSON list [rad], per joint (`env.action_scale`: the robot's one scale, or 0.25 · effort_limit / kp) |
//! | `vms.action_mode` | `absolute` (q* = default_pos + action_scale · a) or `residual` (q* = q_ref(t + 1) + action_scale · a: the next reference frame's joints, which the runtime reads from the clip it tracks) |
//! | `vms.kp`, `vms.kd` | JSON lists [N m/rad], [N m s/rad], the training gains |
//! | `vms.effort_limit` | JSON list [N m] |
//! | `vms.control_hz`, `vms.physics_hz` | 50, 200 |
//! | `vms.keybodies` | JSON list of keybody names (order of the keybody blocks) |
//! | `vms.armature` | JSON list [kg m²], the joints' reflected rotor inertia the engine simulates (not in the URDF) |
//! | `vms.obs_spec` | JSON, [`crate::obs_spec`]: every input field's meaning, frame and time, the reference's derivation, keybody offsets, the action and PD law, start and termination (versioned) |

use vms_config::obs::Layout;
use vms_robot::Robot;

use crate::error::ActorError;
use crate::loaded::{observation_of, LoadedPolicy};
use crate::obs_spec::{obs_spec, Actuation};

fn layout_json(l: &Layout) -> serde_json::Value {
    serde_json::Value::Array(
        l.fields
            .iter()
            .map(|f| serde_json::json!({"name": f.name, "offset": f.offset, "dim": f.dim}))
            .collect(),
    )
}

/// The metadata of an exported policy.
pub fn metadata(loaded: &LoadedPolicy, robot: &Robot) -> Vec<(String, String)> {
    let cfg = &loaded.config;
    let layouts = vms_config::g1_layouts(&cfg.env);
    let act = Actuation::of(&cfg.env, robot);
    let s = |v: serde_json::Value| v.to_string();
    let obs = serde_json::json!({
        "horizon": layouts.params.horizon,
        "history": layouts.params.history,
        "keybodies": layouts.params.keybodies,
        "teacher_state": layout_json(&layouts.teacher_state),
        "teacher_goal": layout_json(&layouts.teacher_goal),
        "student_state": layout_json(&layouts.student_state),
        "student_goal": layout_json(&layouts.student_goal),
    });
    let physics_hz = (1.0 / vms_sim::PHYSICS_DT).round();
    let kind = loaded.kind().name();
    let shape = &loaded.policy.shape;
    let observation = observation_of(loaded);
    let mut out: Vec<(String, String)> = vec![
        ("vms.policy_kind".into(), kind.into()),
        (
            "vms.policy_version".into(),
            loaded.meta.policy_version.to_string(),
        ),
        (
            "vms.training_step".into(),
            loaded.meta.training_step.to_string(),
        ),
        ("vms.observation".into(), observation.name().into()),
        ("vms.obs_layout".into(), s(obs)),
        ("vms.obs_layout_hash".into(), layouts.hash()),
        ("vms.obs_dim".into(), shape.row_dim().to_string()),
        ("vms.action_dim".into(), vms_robot::G1_DOF.to_string()),
        (
            "vms.joint_names".into(),
            s(serde_json::json!(robot.model.dof_names())),
        ),
        (
            "vms.default_pos".into(),
            s(serde_json::json!(robot.default_pose().to_vec())),
        ),
        (
            "vms.action_scale".into(),
            s(serde_json::json!(act.action_scale.to_vec())),
        ),
        ("vms.action_mode".into(), cfg.env.action.name().into()),
        ("vms.kp".into(), s(serde_json::json!(act.kp.to_vec()))),
        ("vms.kd".into(), s(serde_json::json!(act.kd.to_vec()))),
        (
            "vms.effort_limit".into(),
            s(serde_json::json!(act.effort.to_vec())),
        ),
        (
            "vms.armature".into(),
            s(serde_json::json!(act.armature.to_vec())),
        ),
        (
            "vms.control_hz".into(),
            (physics_hz / cfg.env.decimation as f64).to_string(),
        ),
        ("vms.physics_hz".into(), physics_hz.to_string()),
        (
            "vms.keybodies".into(),
            s(serde_json::json!(robot
                .config
                .keybody
                .iter()
                .map(|k| k.name.clone())
                .collect::<Vec<_>>())),
        ),
        (
            "vms.obs_spec".into(),
            s(obs_spec(&cfg.env, observation, robot)),
        ),
    ];
    if let Some(e) = &shape.encoder {
        let enc = serde_json::json!({
            "history_offset": e.offset,
            "history_dim": e.history_dim(),
            "steps": e.steps,
            "features": e.features,
            "latent": e.latent,
            "channels": e.config.channels,
            "kernel": e.config.kernel,
            "stride": e.config.stride,
        });
        out.push(("vms.encoder".into(), s(enc)));
    }
    out
}

/// The ONNX file of a loaded checkpoint.
pub fn onnx(loaded: &LoadedPolicy, robot: &Robot) -> Result<Vec<u8>, ActorError> {
    Ok(vms_policy::onnx::export(
        &loaded.policy,
        &metadata(loaded, robot),
    )?)
}
