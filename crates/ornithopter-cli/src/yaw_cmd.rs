//! `ornithopter yaw ...` (issue 4, in progress on its own branch).

/// Yaw-plane commands.
#[derive(clap::Args, Debug)]
pub struct YawArgs {}

/// Runs a yaw command.
pub fn run(_args: YawArgs) -> anyhow::Result<()> {
    anyhow::bail!("the yaw-plane commands are not built yet")
}

/// Writes the yaw-plane figures (none yet).
pub fn reproduce(_out: &std::path::Path) -> anyhow::Result<Vec<crate::report::FigureEntry>> {
    Ok(Vec::new())
}
