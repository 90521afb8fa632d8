//! The signing key on disk, beside the parameter file (`params.toml` -> `params.signing-key`):
//! 32 key bytes then the 8-byte little-endian timestamp (PX4's record), mode 0600, written
//! atomically (temp file, fsync, rename). An all-zero record means "signing off" (as PX4 writes
//! when signing is disabled). The key is never logged.

use super::signing::{Key, KEY_LEN};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Record length, bytes.
pub const RECORD_LEN: usize = KEY_LEN + 8;

/// A key file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum KeyFileError {
    /// Reading or writing failed.
    #[error("signing key file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not a 40-byte record.
    #[error("signing key file {path}: {len} bytes, expected {RECORD_LEN}")]
    Length {
        /// The file.
        path: PathBuf,
        /// Its length.
        len: usize,
    },
}

/// The key file that goes with a parameter file.
pub fn beside(params_file: &Path) -> PathBuf {
    params_file.with_extension("signing-key")
}

/// The stored key (`None`: signing off, or no file) and timestamp.
pub fn load(path: &Path) -> Result<(Option<Key>, u64), KeyFileError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok((None, 0)),
        Err(source) => {
            return Err(KeyFileError::Io {
                path: path.into(),
                source,
            })
        }
    };
    if bytes.len() != RECORD_LEN {
        return Err(KeyFileError::Length {
            path: path.into(),
            len: bytes.len(),
        });
    }
    let mut key = [0u8; KEY_LEN];
    key.copy_from_slice(&bytes[..KEY_LEN]);
    let mut ts = [0u8; 8];
    ts.copy_from_slice(&bytes[KEY_LEN..]);
    Ok((Key::new(key), u64::from_le_bytes(ts)))
}

/// Store a key (`None`: the all-zero "off" record) and timestamp.
pub fn store(path: &Path, key: Option<&Key>, timestamp: u64) -> Result<(), KeyFileError> {
    let io = |source| KeyFileError::Io {
        path: path.into(),
        source,
    };
    let mut record = [0u8; RECORD_LEN];
    if let Some(k) = key {
        record[..KEY_LEN].copy_from_slice(k.bytes());
    }
    record[KEY_LEN..].copy_from_slice(&timestamp.to_le_bytes());
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut opts = std::fs::OpenOptions::new();
        opts.write(true).create(true).truncate(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(0o600);
        }
        let mut f = opts.open(&tmp).map_err(io)?;
        f.write_all(&record).map_err(io)?;
        f.sync_all().map_err(io)?;
    }
    std::fs::rename(&tmp, path).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_off_record_and_bad_files() {
        let dir = std::env::temp_dir().join(format!("mpc-sitl-keyfile-{}", std::process::id()));
        let p = beside(&dir.join("params.toml"));
        assert_eq!(p.file_name().unwrap(), "params.signing-key");
        assert!(load(&p).unwrap().0.is_none(), "no file: off");
        let k = Key::new([3; KEY_LEN]).unwrap();
        store(&p, Some(&k), 12345).unwrap();
        assert_eq!(load(&p).unwrap(), (Some(k), 12345));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&p).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "only the owner may read the key");
        }
        store(&p, None, 0).unwrap();
        assert_eq!(load(&p).unwrap(), (None, 0));
        std::fs::write(&p, [1u8; 7]).unwrap();
        assert!(matches!(load(&p), Err(KeyFileError::Length { len: 7, .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
