//! Output files, written atomically: each file is written to a temporary name in its own
//! directory and renamed into place, so a reader (or a crash) never sees half a file, and a file
//! from an earlier run is replaced whole or not at all.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Errors writing output.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    // The cause is in the message and deliberately not a `source`: `{:#}` (anyhow, the CLI) would
    // print it twice.
    #[error("cannot write {path}: {cause}")]
    Io { path: PathBuf, cause: std::io::Error },
    #[error("cannot encode {path}: {message}")]
    Encode { path: PathBuf, message: String },
}

/// A run's output folder.
#[derive(Debug, Clone)]
pub struct OutputDir {
    pub path: PathBuf,
}

impl OutputDir {
    /// Creates the folder (and its parents) if needed.
    pub fn create(path: &Path) -> Result<OutputDir, OutputError> {
        std::fs::create_dir_all(path).map_err(|cause| OutputError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Ok(OutputDir {
            path: path.to_path_buf(),
        })
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Writes bytes to `name` atomically.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<PathBuf, OutputError> {
        let path = self.file(name);
        write_atomic(&path, bytes)?;
        Ok(path)
    }

    /// Writes a value as pretty JSON.
    pub fn write_json<T: serde::Serialize>(&self, name: &str, value: &T) -> Result<PathBuf, OutputError> {
        let text = serde_json::to_string_pretty(value).map_err(|e| OutputError::Encode {
            path: self.file(name),
            message: e.to_string(),
        })?;
        self.write(name, (text + "\n").as_bytes())
    }

    /// Writes a CSV with a header and rows of numbers.
    pub fn write_csv(&self, name: &str, header: &[&str], rows: impl Iterator<Item = Vec<f64>>) -> Result<PathBuf, OutputError> {
        let mut s = header.join(",");
        s.push('\n');
        for row in rows {
            let mut first = true;
            for v in row {
                if !first {
                    s.push(',');
                }
                first = false;
                let _ = write!(s, "{v:.12e}");
            }
            s.push('\n');
        }
        self.write(name, s.as_bytes())
    }
}

/// The largest input text file read (case, table, mesh), bytes: a guard against being pointed at a
/// device or a huge unrelated file.
pub const MAX_INPUT_BYTES: u64 = 512 * 1024 * 1024;

/// Reads a text input file, refusing anything that is not a regular file or is larger than
/// [`MAX_INPUT_BYTES`] (so `/dev/zero` or a FIFO gives an error instead of blocking forever).
pub fn read_input(path: &Path) -> std::io::Result<String> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file"));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} bytes is larger than the {} MiB an input file may have", meta.len(), MAX_INPUT_BYTES >> 20),
        ));
    }
    std::fs::read_to_string(path)
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |cause| OutputError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_and_leaves_no_temporaries() {
        let dir = std::env::temp_dir().join(format!("flapfsi-out-{}", std::process::id()));
        let out = OutputDir::create(&dir).unwrap();
        out.write("a.txt", b"first").unwrap();
        out.write("a.txt", b"second").unwrap();
        assert_eq!(std::fs::read(dir.join("a.txt")).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1, "{names:?}");
        // a directory that cannot be created is an error, not a panic
        let bad = dir.join("a.txt").join("sub");
        assert!(write_atomic(&bad.join("x"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// File name of a run's restart checkpoint in its output folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

impl OutputDir {
    /// Writes `value` as the folder's checkpoint ([`CHECKPOINT_FILE`], atomically; bincode: compact, every
    /// f64 bit-exact, NaN included).
    pub fn write_checkpoint<T: serde::Serialize>(&self, value: &T) -> Result<PathBuf, OutputError> {
        use bincode::Options as _;
        let bytes = bincode::DefaultOptions::new()
            .serialize(value)
            .map_err(|e| OutputError::Encode { path: self.file(CHECKPOINT_FILE), message: e.to_string() })?;
        self.write(CHECKPOINT_FILE, &bytes)
    }
}

/// Reads the checkpoint ([`CHECKPOINT_FILE`]) in `dir` that [`OutputDir::write_checkpoint`] wrote, if it is
/// one `is_ours` accepts (its format tag); otherwise an error naming the file and `kind`, the checkpoint
/// expected. Every length read is bounded by the file's size, so a foreign or damaged file cannot make it
/// allocate without bound.
pub fn read_checkpoint<T: serde::de::DeserializeOwned>(dir: &Path, kind: &str, is_ours: impl Fn(&T) -> bool) -> Result<T, String> {
    use bincode::Options as _;
    let path = dir.join(CHECKPOINT_FILE);
    let bytes = std::fs::read(&path).map_err(|e| format!("reading the checkpoint {}: {e}", path.display()))?;
    bincode::DefaultOptions::new().with_limit(bytes.len() as u64).deserialize::<T>(&bytes).ok().filter(|v| is_ours(v)).ok_or_else(|| {
        // every checkpoint starts with its format tag: name it when it can be read (another version's,
        // or the other run kind's)
        let tag = bincode::DefaultOptions::new()
            .with_limit(bytes.len() as u64)
            .allow_trailing_bytes()
            .deserialize::<String>(&bytes)
            .ok()
            .filter(|t| t.starts_with("flapfsi "))
            .map(|t| format!(" (it starts as a `{t}`: cut short, or written by another version of flapfsi or by another kind of run)"))
            .unwrap_or_default();
        format!("{} is truncated or not a checkpoint of {kind}{tag}", path.display())
    })
}
