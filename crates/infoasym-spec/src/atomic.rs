//! Small shared utilities that must behave identically everywhere: atomic file writes (zoo
//! publishes, checkpoints, metrics) and the episode-seed derivation (environments, trainer).

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, fsynced, renamed
/// over `path`, then the folder fsynced. A crash leaves either the old file or the new one.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        sync_dir(dir);
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Copies `from` to `to` atomically (read whole, then [`atomic_write`]): a results or run folder
/// never holds half a copied table.
pub fn atomic_copy(from: &Path, to: &Path) -> std::io::Result<()> {
    atomic_write(to, &std::fs::read(from)?)
}

/// fsyncs a folder (best effort: some file systems refuse).
pub fn sync_dir(dir: &Path) {
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Seed of episode `episode` of environment `index` (SplitMix64 of the triple), so trajectories
/// never depend on thread counts or scheduling.
pub fn episode_seed(seed: u64, index: usize, episode: u64) -> u64 {
    let mut z = seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ episode.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
