//! Checkpoint files: named blobs in one file, written atomically (temp + fsync + rename) and
//! sealed with a sha256, so a killed run leaves either the previous checkpoint or the new one,
//! and a truncated or corrupted file is refused, not half-loaded.

use crate::LearnError;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::Path;

const MAGIC: &[u8; 8] = b"IACKPT01";

/// Writes `parts` to `path` atomically.
pub fn write(path: &Path, parts: &BTreeMap<String, Vec<u8>>) -> Result<(), LearnError> {
    let mut body = Vec::new();
    body.extend_from_slice(MAGIC);
    body.extend_from_slice(&(parts.len() as u64).to_le_bytes());
    for (name, data) in parts {
        body.extend_from_slice(&(name.len() as u64).to_le_bytes());
        body.extend_from_slice(name.as_bytes());
        body.extend_from_slice(&(data.len() as u64).to_le_bytes());
        body.extend_from_slice(data);
    }
    let digest = Sha256::digest(&body);
    body.extend_from_slice(&digest);
    atomic_write(path, &body)
}

/// Writes `bytes` to `path` atomically (see [`infoasym_spec::atomic::atomic_write`]).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), LearnError> {
    infoasym_spec::atomic::atomic_write(path, bytes).map_err(|e| LearnError::io(path, e))
}

/// Reads a checkpoint written by [`write()`], verifying its seal.
pub fn read(path: &Path) -> Result<BTreeMap<String, Vec<u8>>, LearnError> {
    let bytes = std::fs::read(path).map_err(|e| LearnError::io(path, e))?;
    let corrupt = |m: &str| LearnError::Corrupt { what: "checkpoint", path: path.into(), message: m.into() };
    if bytes.len() < MAGIC.len() + 8 + 32 || &bytes[..8] != MAGIC {
        return Err(corrupt("not an infoasym checkpoint (bad magic or too short)"));
    }
    let (body, digest) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != digest {
        return Err(corrupt("sha256 seal mismatch (truncated or modified)"));
    }
    let mut pos = 8;
    let mut take = |n: usize| -> Result<&[u8], LearnError> {
        let s = body.get(pos..pos + n).ok_or_else(|| corrupt("entry runs past the end"))?;
        pos += n;
        Ok(s)
    };
    let u64_at = |s: &[u8]| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])) as usize;
    let count = u64_at(take(8)?);
    let mut parts = BTreeMap::new();
    for _ in 0..count {
        let n = u64_at(take(8)?);
        let name = String::from_utf8(take(n)?.to_vec()).map_err(|_| corrupt("entry name is not UTF-8"))?;
        let len = u64_at(take(8)?);
        parts.insert(name, take(len)?.to_vec());
    }
    Ok(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_tamper_detection() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("ck.bin");
        let mut parts = BTreeMap::new();
        parts.insert("a".to_string(), vec![1, 2, 3]);
        parts.insert("b".to_string(), vec![]);
        write(&p, &parts).unwrap();
        assert_eq!(read(&p).unwrap(), parts);
        let mut bytes = std::fs::read(&p).unwrap();
        bytes[12] ^= 1;
        std::fs::write(&p, &bytes).unwrap();
        assert!(read(&p).unwrap_err().to_string().contains("seal"));
        std::fs::write(&p, &bytes[..20]).unwrap();
        assert!(read(&p).is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temp files left behind");
    }
}
