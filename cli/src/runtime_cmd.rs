//! `vms runtime …`: the deployable loop, which is its own binary (`vms-runtime`, built by
//! `cargo build --release -p vms-runtime`: tract and DDS stay out of `vms`'s build). This
//! subcommand replaces the process with that binary — found beside `vms`, else on `PATH` — and
//! hands it every argument, so signals (Ctrl-C, SIGTERM → damping) go straight to it.

use std::ffi::OsString;
use std::os::unix::process::CommandExt;
use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

#[derive(Args)]
#[command(disable_help_flag = true)]
pub struct RuntimeArgs {
    /// The arguments of `vms-runtime` (`vms runtime --help` prints them).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<OsString>,
}

/// `vms-runtime` beside this executable, else the name for a `PATH` search.
fn binary() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|p| Some(p.parent()?.join("vms-runtime")))
        .filter(|p| p.is_file())
        .unwrap_or_else(|| PathBuf::from("vms-runtime"))
}

pub fn run(a: RuntimeArgs) -> anyhow::Result<()> {
    let bin = binary();
    let err = std::process::Command::new(&bin).args(&a.args).exec();
    if err.kind() == std::io::ErrorKind::NotFound {
        bail!(
            "vms runtime needs the vms-runtime binary beside vms or on PATH \
             (cargo build --release -p vms-runtime)"
        );
    }
    bail!("{}: {err}", bin.display())
}
