//! A bounds check of a NetCDF classic header before the netcdf3 crate parses it. The crate
//! reserves memory from the counts it reads (`Vec::with_capacity(number of dimensions)`), so a
//! corrupt count aborts the process with a failed multi-gigabyte allocation, and it indexes
//! dimensions by the ids it reads. Walking the header once, with every count bounded by the bytes
//! that remain and every dimension id checked, turns those files into ordinary errors.

use std::io::Read;
use std::path::Path;

/// Headers larger than this are refused (tecpiv's are a few kilobytes).
const MAX_HEADER: u64 = 64 << 20;

const ABSENT: u32 = 0;
const NC_DIMENSION: u32 = 0x0A;
const NC_VARIABLE: u32 = 0x0B;
const NC_ATTRIBUTE: u32 = 0x0C;

/// Ok when the header of `path` is well formed enough to hand to the netcdf3 crate.
pub fn check_header(path: &Path) -> std::result::Result<(), String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut bytes = Vec::new();
    file.take(MAX_HEADER)
        .read_to_end(&mut bytes)
        .map_err(|e| e.to_string())?;
    Walker { b: &bytes, pos: 0 }.header()
}

struct Walker<'a> {
    b: &'a [u8],
    pos: usize,
}

type Step<T> = std::result::Result<T, String>;

impl Walker<'_> {
    fn header(&mut self) -> Step<()> {
        if self.take(3)? != b"CDF" {
            return Err("not a NetCDF file (no 'CDF' magic)".into());
        }
        let offset_bytes = match self.take(1)?[0] {
            1 => 4,
            2 => 8,
            5 => return Err("NetCDF CDF-5 (64-bit data) is not supported".into()),
            v => return Err(format!("unknown NetCDF version byte {v}")),
        };
        self.u32()?; // number of records
        let ndims = self.list(NC_DIMENSION, 8, |w| {
            w.name()?;
            w.u32().map(|_| ())
        })?;
        self.attributes()?;
        self.list(NC_VARIABLE, 8, |w| {
            w.name()?;
            let n = w.count(4)?;
            for _ in 0..n {
                let id = w.u32()? as usize;
                if id >= ndims {
                    return Err(format!("dimension id {id} of {ndims} dimensions"));
                }
            }
            w.attributes()?;
            w.nc_type()?;
            w.u32()?; // vsize
            w.take(offset_bytes).map(|_| ())
        })?;
        Ok(())
    }

    fn attributes(&mut self) -> Step<usize> {
        self.list(NC_ATTRIBUTE, 12, |w| {
            w.name()?;
            let size = w.nc_type()?;
            let n = w.count(size)?;
            w.take(padded(n * size)).map(|_| ())
        })
    }

    /// A tagged list: ABSENT with count 0, or `tag` with `count` elements of at least
    /// `min_bytes` each.
    fn list(
        &mut self,
        tag: u32,
        min_bytes: usize,
        mut item: impl FnMut(&mut Self) -> Step<()>,
    ) -> Step<usize> {
        let found = self.u32()?;
        let n = self.count(min_bytes)?;
        if found == ABSENT {
            return if n == 0 {
                Ok(0)
            } else {
                Err(format!("absent list with {n} elements"))
            };
        }
        if found != tag {
            return Err(format!("list tag {found:#x} where {tag:#x} was expected"));
        }
        for _ in 0..n {
            item(self)?;
        }
        Ok(n)
    }

    /// Byte size of a NetCDF classic type.
    fn nc_type(&mut self) -> Step<usize> {
        match self.u32()? {
            1 | 2 => Ok(1),
            3 => Ok(2),
            4 | 5 => Ok(4),
            6 => Ok(8),
            t => Err(format!("unknown NetCDF type {t}")),
        }
    }

    fn name(&mut self) -> Step<()> {
        let n = self.count(1)?;
        self.take(padded(n)).map(|_| ())
    }

    /// A count whose elements (at least `min_bytes` each) must fit in the remaining bytes.
    fn count(&mut self, min_bytes: usize) -> Step<usize> {
        let n = self.u32()? as usize;
        let left = self.b.len() - self.pos;
        if n.saturating_mul(min_bytes.max(1)) > left {
            return Err(format!(
                "count {n} at byte {} runs past the end of the file (truncated or damaged)",
                self.pos - 4
            ));
        }
        Ok(n)
    }

    fn u32(&mut self) -> Step<u32> {
        let b = self.take(4)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn take(&mut self, n: usize) -> Step<&[u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(format!("header truncated at byte {}", self.pos));
        };
        let s = &self.b[self.pos..end];
        self.pos = end;
        Ok(s)
    }
}

fn padded(n: usize) -> usize {
    n.div_ceil(4) * 4
}
