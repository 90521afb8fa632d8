//! The file tree the FTP server shows, read-only: the log folder as `/log` and, where PX4 keeps
//! it, `/fs/microsd/log`; nothing else. A path never leaves the log folder: `..` is refused,
//! and a symlink is followed only when it stays inside (its target checked after resolving).

use std::fs;
use std::path::{Path, PathBuf};

/// ENOTDIR, EISDIR, EIO: the errno values a FailErrno NAK carries (Linux numbering, as PX4).
pub const ENOTDIR: u8 = 20;
/// Is a directory.
pub const EISDIR: u8 = 21;
/// I/O error.
pub const EIO: u8 = 5;

/// What a path names.
#[derive(Debug, PartialEq)]
pub enum Node {
    /// A folder of our own making, with these sub-folders.
    Virtual(&'static [&'static str]),
    /// A folder inside the log folder.
    Dir(PathBuf),
    /// A file inside the log folder.
    File(PathBuf),
}

/// Why a path cannot be served.
#[derive(Debug, PartialEq)]
pub enum FsError {
    /// No such file or folder (or outside the tree).
    NotFound,
    /// An OS error, its errno.
    Errno(u8),
}

impl From<std::io::Error> for FsError {
    fn from(e: std::io::Error) -> Self {
        match e.kind() {
            std::io::ErrorKind::NotFound => FsError::NotFound,
            _ => FsError::Errno(e.raw_os_error().map_or(EIO, |n| n.clamp(1, 255) as u8)),
        }
    }
}

/// Resolve `path` (absolute or not; `/` separated) in the tree over `log_dir`.
pub fn resolve(log_dir: Option<&Path>, path: &str) -> Result<Node, FsError> {
    let mut parts = vec![];
    for c in path.split('/') {
        match c {
            "" | "." => {}
            ".." => return Err(FsError::NotFound),
            c => parts.push(c),
        }
    }
    let rest: &[&str] = match parts.as_slice() {
        [] => return Ok(Node::Virtual(&["fs", "log"])),
        ["fs"] => return Ok(Node::Virtual(&["microsd"])),
        ["fs", "microsd"] => return Ok(Node::Virtual(&["log"])),
        ["log", rest @ ..] | ["fs", "microsd", "log", rest @ ..] => rest,
        _ => return Err(FsError::NotFound),
    };
    let Some(base) = log_dir else {
        return if rest.is_empty() {
            Ok(Node::Virtual(&[]))
        } else {
            Err(FsError::NotFound)
        };
    };
    let Ok(base) = base.canonicalize() else {
        // No flight logged yet: an empty log folder.
        return if rest.is_empty() {
            Ok(Node::Virtual(&[]))
        } else {
            Err(FsError::NotFound)
        };
    };
    let real = rest
        .iter()
        .fold(base.clone(), |p, c| p.join(c))
        .canonicalize()?;
    if !real.starts_with(&base) {
        return Err(FsError::NotFound);
    }
    let m = fs::metadata(&real)?;
    Ok(if m.is_dir() {
        Node::Dir(real)
    } else if m.is_file() {
        Node::File(real)
    } else {
        return Err(FsError::NotFound);
    })
}

/// The entries of a folder as ListDirectory sends them, in name order: `F<name>\t<size>`,
/// `D<name>`, and `S` (skipped: hidden folders, symlinks, anything else), as PX4 lists.
pub fn entries(node: &Node) -> Result<Vec<String>, FsError> {
    match node {
        Node::Virtual(names) => Ok(names.iter().map(|n| format!("D{n}")).collect()),
        Node::File(_) => Err(FsError::Errno(ENOTDIR)),
        Node::Dir(d) => {
            let mut items: Vec<(String, String)> = fs::read_dir(d)?
                .flatten()
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    let entry = match e.file_type() {
                        Ok(t) if t.is_file() => {
                            let size = e.metadata().map_or(0, |m| m.len());
                            format!("F{name}\t{size}")
                        }
                        Ok(t) if t.is_dir() && !name.starts_with('.') => format!("D{name}"),
                        _ => "S".to_string(),
                    };
                    (name, entry)
                })
                .collect();
            items.sort();
            Ok(items.into_iter().map(|(_, e)| e).collect())
        }
    }
}

/// CRC-32 as PX4's `crc32part` computes it for CalcFileCRC32 (reflected 0xEDB88320, initial 0,
/// no final inversion), continued from `crc`.
pub fn crc32(bytes: &[u8], mut crc: u32) -> u32 {
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    crc
}

/// The CRC of a whole file.
pub fn file_crc32(p: &Path) -> Result<u32, FsError> {
    use std::io::Read;
    let mut f = fs::File::open(p)?;
    let mut buf = vec![0u8; 16 * 1024];
    let mut crc = 0;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok(crc);
        }
        crc = crc32(&buf[..n], crc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_is_px4s_crc32part() {
        assert_eq!(crc32(b"123456789", 0), 0x2dfd_2d88);
        assert_eq!(crc32(b"6789", crc32(b"12345", 0)), 0x2dfd_2d88);
    }

    #[test]
    fn the_tree_is_the_log_folder_and_nothing_escapes_it() {
        let top = std::env::temp_dir().join(format!("mpc-sitl-ftpfs-{}", std::process::id()));
        let _ = fs::remove_dir_all(&top);
        let log = top.join("log");
        fs::create_dir_all(log.join("2026-12-17")).unwrap();
        fs::create_dir_all(log.join(".hidden")).unwrap();
        fs::write(log.join("2026-12-17/08_00_00.ulg"), [1u8; 10]).unwrap();
        fs::write(top.join("secret.txt"), b"outside").unwrap();
        std::os::unix::fs::symlink(top.join("secret.txt"), log.join("out.ulg")).unwrap();
        std::os::unix::fs::symlink(&top, log.join("up")).unwrap();
        let l = Some(log.as_path());
        assert_eq!(resolve(l, "/"), Ok(Node::Virtual(&["fs", "log"])));
        assert_eq!(resolve(l, "/fs/microsd"), Ok(Node::Virtual(&["log"])));
        let day = log.canonicalize().unwrap().join("2026-12-17");
        assert_eq!(resolve(l, "/log/2026-12-17/"), Ok(Node::Dir(day.clone())));
        assert_eq!(
            resolve(l, "fs/microsd/log/./2026-12-17/08_00_00.ulg"),
            Ok(Node::File(day.join("08_00_00.ulg")))
        );
        for bad in [
            "/log/../secret.txt",
            "/log/2026-12-17/../../secret.txt",
            "/log/out.ulg",
            "/log/up/secret.txt",
            "/etc/extras/component_general.json.xz",
            "@PARAM/param.pck",
            "/log/missing.ulg",
        ] {
            assert_eq!(resolve(l, bad), Err(FsError::NotFound), "{bad}");
        }
        let root = resolve(l, "/log").unwrap();
        assert_eq!(entries(&root).unwrap(), ["S", "D2026-12-17", "S", "S"]);
        let f = resolve(l, "/log/2026-12-17").unwrap();
        assert_eq!(entries(&f).unwrap(), ["F08_00_00.ulg\t10"]);
        assert_eq!(entries(&resolve(l, "/").unwrap()).unwrap(), ["Dfs", "Dlog"]);
        // No log folder yet: an empty /log, nothing below it.
        let none = Some(top.join("nothing"));
        assert_eq!(resolve(none.as_deref(), "/log"), Ok(Node::Virtual(&[])));
        assert_eq!(resolve(none.as_deref(), "/log/a"), Err(FsError::NotFound));
        fs::remove_dir_all(&top).unwrap();
    }
}
