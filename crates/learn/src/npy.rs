//! NPY files (NumPy format 1.0) streamed to disk, and a header reader that checks them.
//!
//! Datasets are far larger than memory (3000 episodes × 321 frames is 6.6 GB), so the writer
//! puts the header with the final shape first and then takes rows in order.
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

const MAGIC: &[u8] = b"\x93NUMPY";

/// Element types we write and read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// `|u1`.
    U8,
    /// `<f4`.
    F32,
}

impl Dtype {
    fn descr(self) -> &'static str {
        match self {
            Dtype::U8 => "|u1",
            Dtype::F32 => "<f4",
        }
    }

    /// Bytes per element.
    pub fn size(self) -> usize {
        match self {
            Dtype::U8 => 1,
            Dtype::F32 => 4,
        }
    }
}

/// The header of a version-1.0 NPY file for a C-order array of `shape`.
pub fn header(dtype: Dtype, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [one] => format!("({one},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': {dims}, }}",
        dtype.descr()
    );
    // Magic (6) + version (2) + length (2) + dict + '\n' must be a multiple of 64.
    let total = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - total % 64) % 64));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Streams an array of known shape to an NPY file, checking that exactly that many bytes
/// arrive before it is closed.
pub struct NpyWriter {
    path: PathBuf,
    out: BufWriter<File>,
    expected: u64,
    written: u64,
}

impl NpyWriter {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, dtype: Dtype, shape: &[usize]) -> Result<NpyWriter> {
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let mut out = BufWriter::with_capacity(8 << 20, file);
        out.write_all(&header(dtype, shape))
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(NpyWriter {
            path: path.to_owned(),
            out,
            expected: shape.iter().product::<usize>() as u64 * dtype.size() as u64,
            written: 0,
        })
    }

    /// Appends raw little-endian element bytes.
    pub fn write(&mut self, bytes: &[u8]) -> Result<()> {
        self.written += bytes.len() as u64;
        if self.written > self.expected {
            bail!("{}: more data than the declared shape", self.path.display());
        }
        self.out
            .write_all(bytes)
            .with_context(|| format!("writing {}", self.path.display()))
    }

    /// Flushes and checks the size.
    pub fn finish(mut self) -> Result<()> {
        if self.written != self.expected {
            bail!(
                "{}: wrote {} of {} data bytes",
                self.path.display(),
                self.written,
                self.expected
            );
        }
        self.out
            .flush()
            .with_context(|| format!("writing {}", self.path.display()))?;
        self.out
            .get_ref()
            .sync_all()
            .with_context(|| format!("syncing {}", self.path.display()))
    }
}

/// What an NPY header says.
#[derive(Clone, Debug, PartialEq)]
pub struct NpyInfo {
    /// Element type.
    pub dtype: Dtype,
    /// Shape.
    pub shape: Vec<usize>,
    /// Offset of the data.
    pub data_offset: usize,
}

/// Reads and checks the header of an NPY file, and that the file holds all its data.
pub fn read_info(path: &Path) -> Result<NpyInfo> {
    let mut f = File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let len = f.metadata()?.len();
    let mut pre = [0u8; 10];
    f.read_exact(&mut pre)
        .with_context(|| format!("{}: too short for an NPY header", path.display()))?;
    if &pre[..6] != MAGIC {
        bail!("{}: not an NPY file (bad magic)", path.display());
    }
    if pre[6] != 1 {
        bail!(
            "{}: NPY version {}.{} is not supported",
            path.display(),
            pre[6],
            pre[7]
        );
    }
    let hlen = u16::from_le_bytes([pre[8], pre[9]]) as usize;
    let mut dict = vec![0u8; hlen];
    f.read_exact(&mut dict)
        .with_context(|| format!("{}: truncated NPY header", path.display()))?;
    let dict = String::from_utf8(dict)
        .with_context(|| format!("{}: header is not text", path.display()))?;
    let dtype = if dict.contains("'descr': '|u1'") {
        Dtype::U8
    } else if dict.contains("'descr': '<f4'") {
        Dtype::F32
    } else {
        bail!("{}: unsupported dtype in {dict:?}", path.display());
    };
    if !dict.contains("'fortran_order': False") {
        bail!("{}: Fortran-order arrays are not supported", path.display());
    }
    let shape_txt = dict
        .split("'shape': (")
        .nth(1)
        .and_then(|s| s.split(')').next())
        .with_context(|| format!("{}: header has no shape", path.display()))?;
    let shape = shape_txt
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| s.parse::<usize>())
        .collect::<std::result::Result<Vec<_>, _>>()
        .with_context(|| format!("{}: bad shape {shape_txt:?}", path.display()))?;
    let data_offset = 10 + hlen;
    let need = shape.iter().product::<usize>() as u64 * dtype.size() as u64;
    if len - (data_offset as u64).min(len) != need {
        bail!(
            "{}: holds {} data bytes but shape {shape:?} needs {need}",
            path.display(),
            len.saturating_sub(data_offset as u64)
        );
    }
    Ok(NpyInfo {
        dtype,
        shape,
        data_offset,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_parsable() {
        let h = header(Dtype::U8, &[3, 321, 2, 57, 60]);
        assert_eq!(h.len() % 64, 0);
        assert_eq!(h.last(), Some(&b'\n'));
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("a.npy");
        let mut w = NpyWriter::create(&p, Dtype::U8, &[2, 3]).expect("create");
        w.write(&[1, 2, 3, 4, 5, 6]).expect("write");
        w.finish().expect("finish");
        let info = read_info(&p).expect("valid");
        assert_eq!(info.shape, vec![2, 3]);
        assert_eq!(header(Dtype::F32, &[5]).len() % 64, 0);
    }

    #[test]
    fn short_or_corrupt_files_are_errors() {
        let dir = tempfile::tempdir().expect("tmp");
        let p = dir.path().join("short.npy");
        let mut w = NpyWriter::create(&p, Dtype::U8, &[2, 3]).expect("create");
        w.write(&[1, 2, 3]).expect("write");
        assert!(w.finish().is_err());
        assert!(read_info(&p)
            .expect_err("truncated")
            .to_string()
            .contains("needs 6"));
        std::fs::write(&p, b"PK\x03\x04 not numpy").expect("write");
        assert!(read_info(&p)
            .expect_err("magic")
            .to_string()
            .contains("magic"));
        std::fs::write(&p, b"\x93NUMPY").expect("write");
        assert!(read_info(&p).is_err());
        let mut w = NpyWriter::create(&p, Dtype::U8, &[1]).expect("create");
        assert!(w.write(&[1, 2]).is_err());
    }
}
