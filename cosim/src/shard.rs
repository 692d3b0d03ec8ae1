//! Grids that outgrow one machine: deterministic, balanced shards for any batch engine, an
//! append-only journal that a killed run resumes from, and the merge that puts shards back
//! together byte for byte.
//!
//! - A grid's cells are numbered in the order a single run writes them; the grid hash is a
//!   hash of every cell's full description, so shards of different grids never mix.
//! - `--shard I/N` (I = 0 … N−1, as Kubernetes' completion index; Slurm: `--array=0-(N-1)`)
//!   runs the cells of slice I: cells sorted by estimated cost are dealt to the least loaded
//!   slice (ties to the lowest), so slices finish together and every machine computes the
//!   same deal.
//! - The journal (`<out>/<name>.journal`) gets one line per finished cell, `JSON<TAB>hash`,
//!   written whole with one append; a line without its newline or with a wrong hash (a write
//!   cut short by SIGKILL or power loss) is never read back. `--resume` runs only the cells
//!   the journal lacks.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::output::file;
use crate::Error;

/// Slice `index` of `count` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl FromStr for Shard {
    type Err = crate::FlagError;
    fn from_str(s: &str) -> Result<Self, crate::FlagError> {
        let bad = || format!("`{s}`: expected I/N with 0 <= I < N (e.g. 0/4)");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) =
            (i.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
        if count == 0 || index >= count {
            return Err(bad().into());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// The slice of every cell: longest estimated cost first, each to the least loaded slice.
pub(crate) fn deal(costs: &[f64], count: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]).then(a.cmp(&b)));
    let mut load = vec![0.0f64; count];
    let mut slice = vec![0; costs.len()];
    for cell in order {
        let lightest = (0..count).min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b))).expect("count > 0");
        slice[cell] = lightest;
        load[lightest] += costs[cell];
    }
    slice
}

/// FNV-1a, 64 bits: a stable hash (the same on every machine and release).
pub fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325, |h, &b| (h ^ b as u64).wrapping_mul(0x100000001b3))
}

/// The hash of a grid from the full description of each of its cells, in order.
pub fn grid_hash(cells: &[String]) -> String {
    let mut h = 0xcbf29ce484222325u64;
    for c in cells {
        h = fnv(format!("{h:016x}|{c}").as_bytes());
    }
    format!("{h:016x}")
}

#[derive(Serialize, Deserialize, PartialEq)]
struct Header {
    grid: String,
    shard: Option<Shard>,
}

#[derive(Serialize, Deserialize)]
struct Line<T> {
    cell: usize,
    row: T,
}

fn line(json: &str) -> String {
    format!("{json}\t{:016x}\n", fnv(json.as_bytes()))
}

/// The intact lines of a journal's text (JSON with a matching hash and a newline).
fn intact(text: &str) -> impl Iterator<Item = &str> {
    text.split_inclusive('\n').filter_map(|l| {
        let l = l.strip_suffix('\n')?;
        let (json, hash) = l.rsplit_once('\t')?;
        (format!("{:016x}", fnv(json.as_bytes())) == hash).then_some(json)
    })
}

/// The append-only record of finished cells.
pub struct Journal {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

impl Journal {
    /// Opens `path` for `grid` (and `shard`). With `resume`, returns the cells it already holds
    /// (the first row of each); otherwise starts it afresh.
    pub fn open<T: DeserializeOwned>(
        path: &Path,
        grid: &str,
        shard: Option<Shard>,
        resume: bool,
    ) -> Result<(Self, Vec<(usize, T)>), Error> {
        let io = |e: std::io::Error| Error::Io { path: path.display().to_string(), why: e.to_string() };
        let header = Header { grid: grid.to_string(), shard };
        let mut done: Vec<(usize, T)> = Vec::new();
        if resume && path.exists() {
            let text = std::fs::read_to_string(path).map_err(io)?;
            let mut lines = intact(&text);
            let first: Option<Header> = lines.next().and_then(|h| serde_json::from_str(h).ok());
            if first.as_ref() != Some(&header) {
                return Err(Error::Argument(format!(
                    "{} is the journal of another grid or shard; resume with the same arguments, or start afresh \
                        without --resume",
                    path.display()
                )));
            }
            let mut seen = std::collections::BTreeSet::new();
            for l in lines {
                if let Ok(Line { cell, row }) = serde_json::from_str::<Line<T>>(l) {
                    if seen.insert(cell) {
                        done.push((cell, row));
                    }
                }
            }
            // Rewrite the journal with its intact lines only, so a torn tail never sits
            // before the new rows.
            let mut clean = line(&serde_json::to_string(&header).expect("header serialises"));
            for l in intact(&text).skip(1) {
                clean.push_str(&line(l));
            }
            crate::output::write_bytes(path, clean.as_bytes())?;
        } else {
            crate::output::write_bytes(
                path,
                line(&serde_json::to_string(&header).expect("header serialises")).as_bytes(),
            )?;
        }
        let file = std::fs::OpenOptions::new().append(true).open(path).map_err(io)?;
        Ok((Self { path: path.to_path_buf(), file: Mutex::new(file) }, done))
    }

    /// Appends one finished cell as one write.
    pub fn append<T: Serialize>(&self, cell: usize, row: &T) -> Result<(), Error> {
        let json = serde_json::to_string(&Line { cell, row }).expect("rows serialise");
        let mut f = self.file.lock().unwrap_or_else(|e| e.into_inner());
        f.write_all(line(&json).as_bytes())
            .map_err(|e| Error::Io { path: self.path.display().to_string(), why: e.to_string() })
    }
}

/// `shard.json`: what a shard's directory holds, for `merge`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardInfo<G> {
    pub grid_hash: String,
    pub shard: Shard,
    /// Cells in the whole grid, and the ones of this shard.
    pub cells: usize,
    pub shard_cells: Vec<usize>,
    /// What rebuilds the grid (and its plots) without the original command line.
    pub grid: G,
}

/// Reads the shards in `dirs` (their `shard.json` and the rows `read_rows` takes from each
/// directory), checks they are of one grid and cover every cell once, and returns the grid
/// description and the rows in cell order. `label` names a cell in an error.
pub fn merge<G: DeserializeOwned + Clone, T>(
    dirs: &[PathBuf],
    read_rows: impl Fn(&Path) -> Result<Vec<(usize, T)>, Error>,
    label: impl Fn(&G, usize) -> String,
) -> Result<(G, Vec<T>), Error> {
    let mut infos: Vec<(PathBuf, ShardInfo<G>)> = Vec::new();
    for d in dirs {
        let path = d.join(file::SHARD);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| Error::Io { path: path.display().to_string(), why: e.to_string() })?;
        let info: ShardInfo<G> = serde_json::from_str(&text)
            .map_err(|e| Error::Argument(format!("{}: not a shard description: {e}", path.display())))?;
        infos.push((d.clone(), info));
    }
    let (first_dir, first) = infos.first().ok_or_else(|| Error::Argument("merge needs at least one shard".into()))?;
    for (d, i) in &infos {
        if i.grid_hash != first.grid_hash || i.cells != first.cells || i.shard.count != first.shard.count {
            return Err(Error::Argument(format!(
                "{} is a shard of another grid (hash {}, {} cells, {} shards) than {} (hash {}, {} cells, {} shards)",
                d.display(),
                i.grid_hash,
                i.cells,
                i.shard.count,
                first_dir.display(),
                first.grid_hash,
                first.cells,
                first.shard.count
            )));
        }
    }
    let mut rows: Vec<Option<T>> = (0..first.cells).map(|_| None).collect();
    let mut from: Vec<Option<PathBuf>> = vec![None; first.cells];
    for (d, _) in &infos {
        for (cell, row) in read_rows(d)? {
            if cell >= first.cells {
                return Err(Error::Argument(format!(
                    "{}: cell {cell} is beyond the grid's {} cells",
                    d.display(),
                    first.cells
                )));
            }
            if let Some(other) = &from[cell] {
                return Err(Error::Argument(format!(
                    "cell {cell} ({}) is in both {} and {}",
                    label(&first.grid, cell),
                    other.display(),
                    d.display()
                )));
            }
            from[cell] = Some(d.clone());
            rows[cell] = Some(row);
        }
    }
    let missing: Vec<usize> = (0..first.cells).filter(|&c| rows[c].is_none()).collect();
    if !missing.is_empty() {
        let named: Vec<String> = missing.iter().take(10).map(|&c| format!("{c} ({})", label(&first.grid, c))).collect();
        return Err(Error::Argument(format!(
            "{} of {} cells are missing (is a shard not merged or not finished?): {}{}",
            missing.len(),
            first.cells,
            named.join(", "),
            if missing.len() > 10 { ", …" } else { "" }
        )));
    }
    Ok((first.grid.clone(), rows.into_iter().map(|r| r.expect("checked")).collect()))
}

/// A shard's rows as CSV: the columns of the whole grid's file and the cell's grid index last.
pub fn write_rows_with_cell<T: Serialize>(path: &Path, rows: &[(usize, T)]) -> Result<(), Error> {
    let io = |e: String| Error::Io { path: path.display().to_string(), why: e };
    let mut w = csv::Writer::from_writer(Vec::new());
    for (_, r) in rows {
        w.serialize(r).map_err(|e| io(e.to_string()))?;
    }
    let text = String::from_utf8(w.into_inner().map_err(|e| io(e.to_string()))?).map_err(|e| io(e.to_string()))?;
    let mut out = String::with_capacity(text.len() + 8 * rows.len());
    let mut lines = text.lines();
    if let Some(header) = lines.next() {
        out.push_str(header);
        out.push_str(",cell\n");
    }
    for (line, (cell, _)) in lines.zip(rows) {
        out.push_str(&format!("{line},{cell}\n"));
    }
    crate::output::write_bytes(path, out.as_bytes())
}

/// Reads what [`write_rows_with_cell`] wrote: (cell, row).
pub fn read_rows_with_cell<T: DeserializeOwned>(path: &Path) -> Result<Vec<(usize, T)>, Error> {
    let bad = |e: String| Error::Argument(format!("{}: {e}", path.display()));
    let mut r = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let headers = r.headers().map_err(|e| bad(e.to_string()))?.clone();
    if headers.iter().next_back() != Some("cell") {
        return Err(bad("not a shard's file (no `cell` column)".into()));
    }
    let row_headers: csv::StringRecord = headers.iter().take(headers.len() - 1).collect();
    let mut out = Vec::new();
    for (i, record) in r.records().enumerate() {
        let record = record.map_err(|e| bad(e.to_string()))?;
        let cell: usize = record[record.len() - 1].parse().map_err(|_| bad(format!("row {}: bad cell", i + 1)))?;
        let fields: csv::StringRecord = record.iter().take(record.len() - 1).collect();
        let row: T = fields.deserialize(Some(&row_headers)).map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        out.push((cell, row));
    }
    Ok(out)
}

/// The cells of `costs` that slice `shard` runs (all of them without a shard).
pub fn cells_of(costs: &[f64], shard: Option<Shard>) -> Vec<usize> {
    match shard {
        Some(sh) => {
            let slice = deal(costs, sh.count);
            (0..costs.len()).filter(|&c| slice[c] == sh.index).collect()
        }
        None => (0..costs.len()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_deal_balanced_and_deterministic() {
        assert_eq!("2/4".parse::<Shard>().unwrap(), Shard { index: 2, count: 4 });
        for bad in ["4/4", "1/0", "x/2", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let costs: Vec<f64> = (0..100).map(|i| 1.0 + (i % 7) as f64).collect();
        let slice = deal(&costs, 3);
        assert_eq!(slice, deal(&costs, 3));
        let loads: Vec<f64> = (0..3).map(|s| (0..100).filter(|&c| slice[c] == s).map(|c| costs[c]).sum()).collect();
        let (lo, hi) = (loads.iter().cloned().fold(f64::MAX, f64::min), loads.iter().cloned().fold(0.0, f64::max));
        assert!(hi - lo <= 7.0, "{loads:?}");
    }

    #[test]
    fn a_torn_or_corrupt_journal_line_is_never_read_back() {
        let dir = std::env::temp_dir().join(format!("cosim-journal-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.journal");
        let (j, done) = Journal::open::<f64>(&path, "abc", None, false).unwrap();
        assert!(done.is_empty());
        j.append(0, &1.5).unwrap();
        j.append(1, &2.5).unwrap();
        drop(j);
        // A row cut short, and one whose bytes changed.
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("{\"cell\":2,\"row\":3.5}\tdeadbeefdeadbeef\n{\"cell\":3,\"ro");
        std::fs::write(&path, text.replace("2.5", "2.6")).unwrap();
        let (_, done) = Journal::open::<f64>(&path, "abc", None, true).unwrap();
        assert_eq!(done, vec![(0, 1.5)]);
        assert!(Journal::open::<f64>(&path, "other", None, true).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
