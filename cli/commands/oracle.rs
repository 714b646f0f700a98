pub fn run(_a: crate::flags::OracleArgs) -> anyhow::Result<std::process::ExitCode> { anyhow::bail!("todo") }
