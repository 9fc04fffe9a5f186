//! placeholder
use clap::Subcommand;
#[derive(Subcommand)]
pub enum BenchCmd {
    Motion,
}
pub fn run(_c: BenchCmd) -> anyhow::Result<()> {
    Ok(())
}
