//! reproduce
/// Arguments of `reproduce`.
#[derive(clap::Args, Debug)]
pub struct ReproduceArgs {}
/// Runs it.
pub fn run(_a: ReproduceArgs) -> anyhow::Result<()> {
    Ok(())
}
