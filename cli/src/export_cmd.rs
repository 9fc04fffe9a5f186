//! `vms export CHECKPOINT --onnx FILE`: the checkpoint's deterministic policy as one ONNX file
//! (observation normalization inside the graph) with the metadata a robot runtime needs: the
//! observation layout, joint order, default pose, action scale, PD gains, control rate and the
//! policy version (`vms_actor::export` lists the keys); `--urdf FILE` writes the robot model
//! beside it.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use vms_actor::loaded::load_policy;
use vms_robot::Robot;

#[derive(Args)]
pub struct ExportArgs {
    /// The checkpoint (path without extension, or its .json).
    checkpoint: PathBuf,
    /// The ONNX file to write.
    #[arg(long)]
    onnx: PathBuf,
    /// Also writes the robot's URDF here: the kinematics the policy was trained on (keybody
    /// frames, collision geometry), which the observation spec's forward kinematics refers to.
    #[arg(long)]
    urdf: Option<PathBuf>,
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let loaded = load_policy(&a.checkpoint)?;
    let bytes = vms_actor::export::onnx(&loaded, Robot::g1())?;
    let tmp = a.onnx.with_extension("onnx.tmp");
    std::fs::write(&tmp, &bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, &a.onnx).with_context(|| format!("writing {}", a.onnx.display()))?;
    println!(
        "wrote {} ({} bytes): input `{}` ({} values), output `{}` ({} actions), policy version {}",
        a.onnx.display(),
        bytes.len(),
        vms_policy::onnx::INPUT,
        loaded.policy.shape.row_dim(),
        vms_policy::onnx::OUTPUT,
        loaded.policy.shape.action_dim,
        loaded.meta.policy_version
    );
    if let Some(u) = &a.urdf {
        std::fs::write(u, vms_robot::g1::G1_URDF)
            .with_context(|| format!("writing {}", u.display()))?;
        println!("wrote {} (the robot model of the policy)", u.display());
    }
    Ok(())
}
