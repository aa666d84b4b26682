//! A run's log, spooled to disk as the run goes, so that writing the MCAP
//! needs no trace in memory.
//!
//! Runs execute in parallel, one mode per thread, but one scenario's MCAP
//! holds its modes one after the other. Each run therefore writes what its
//! part of the MCAP will hold to two anonymous temporary files (deleted by
//! the OS when the spool is dropped): every tick the time and the base
//! columns, and on every `every`-th tick (the log rate) the full row; and
//! every link-pose sample. [`crate::record::write`] replays the spools, mode
//! by mode, into one MCAP. Memory is a buffer per file whatever the duration.
//!
//! The format is private to this module: native-endian f64 records, replayed
//! bit for bit.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};

use crate::trace::PoseSample;

/// What a run spools while it runs.
#[derive(Debug)]
pub struct Spool {
    rows: BufWriter<File>,
    poses: BufWriter<File>,
    layout: RowLayout,
    ticks: usize,
    pose_samples: usize,
}

/// Which columns every tick carries.
#[derive(Clone, Debug)]
struct RowLayout {
    width: usize,
    /// Columns written on every tick (the base channel).
    every_tick: Vec<usize>,
    /// The full row is written on every `every`-th tick.
    every: usize,
    links: usize,
}

/// A finished spool: read back by [`Log::rows`] and [`Log::poses`].
#[derive(Debug)]
pub struct Log {
    rows: File,
    poses: File,
    layout: RowLayout,
    /// Ticks spooled.
    pub ticks: usize,
    /// Pose samples spooled.
    pub pose_samples: usize,
}

fn io(e: std::io::Error) -> String {
    format!("log spool: {e}")
}

fn put(w: &mut impl Write, v: f64) -> Result<(), String> {
    w.write_all(&v.to_ne_bytes()).map_err(io)
}

fn get(r: &mut impl Read) -> Result<f64, String> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b).map_err(io)?;
    Ok(f64::from_ne_bytes(b))
}

impl Spool {
    /// A spool for rows of `width` signals, of which `every_tick` are logged
    /// every tick and the rest every `every` ticks, and poses of `links` links.
    pub fn new(width: usize, every_tick: Vec<usize>, every: usize, links: usize) -> Result<Spool, String> {
        if let Some(&c) = every_tick.iter().find(|&&c| c >= width) {
            return Err(format!("log spool: column {c} of a {width}-signal row"));
        }
        Ok(Spool {
            rows: BufWriter::new(tempfile::tempfile().map_err(io)?),
            poses: BufWriter::new(tempfile::tempfile().map_err(io)?),
            layout: RowLayout { width, every_tick, every: every.max(1), links },
            ticks: 0,
            pose_samples: 0,
        })
    }

    /// One control tick's row (every signal, in layout order).
    pub fn row(&mut self, t: f64, row: &[f64]) -> Result<(), String> {
        let l = &self.layout;
        if row.len() != l.width {
            return Err(format!("log spool: a row of {} values, the layout has {}", row.len(), l.width));
        }
        put(&mut self.rows, t)?;
        if self.ticks.is_multiple_of(l.every) {
            for &v in row {
                put(&mut self.rows, v)?;
            }
        } else {
            for &c in &l.every_tick {
                put(&mut self.rows, row[c])?;
            }
        }
        self.ticks += 1;
        Ok(())
    }

    /// One pose sample.
    pub fn pose(&mut self, p: &PoseSample) -> Result<(), String> {
        if p.poses.len() != self.layout.links {
            return Err(format!("log spool: {} poses, the robot has {} links", p.poses.len(), self.layout.links));
        }
        put(&mut self.poses, p.t)?;
        for (x, q) in &p.poses {
            for &v in x.iter().chain(q) {
                put(&mut self.poses, v)?;
            }
        }
        self.pose_samples += 1;
        Ok(())
    }

    /// Flush and hand over for reading.
    pub fn finish(self) -> Result<Log, String> {
        let rows = self.rows.into_inner().map_err(|e| io(e.into_error()))?;
        let poses = self.poses.into_inner().map_err(|e| io(e.into_error()))?;
        Ok(Log { rows, poses, layout: self.layout, ticks: self.ticks, pose_samples: self.pose_samples })
    }
}

impl Log {
    /// Ticks between two full rows.
    pub fn every(&self) -> usize {
        self.layout.every
    }

    /// Read each tick's row back in order (columns not spooled on that tick are NaN).
    pub fn rows(&self, mut on_row: impl FnMut(f64, &[f64]) -> Result<(), String>) -> Result<(), String> {
        let l = &self.layout;
        let mut f = &self.rows;
        f.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut r = BufReader::new(f);
        let mut row = vec![f64::NAN; l.width];
        for k in 0..self.ticks {
            let t = get(&mut r)?;
            if k.is_multiple_of(l.every) {
                for v in row.iter_mut() {
                    *v = get(&mut r)?;
                }
            } else {
                row.fill(f64::NAN);
                for &c in &l.every_tick {
                    row[c] = get(&mut r)?;
                }
            }
            on_row(t, &row)?;
        }
        Ok(())
    }

    /// Read each pose sample back in order.
    pub fn poses(&self, mut on_pose: impl FnMut(&PoseSample) -> Result<(), String>) -> Result<(), String> {
        let l = &self.layout;
        let mut f = &self.poses;
        f.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut r = BufReader::new(f);
        let mut p = PoseSample { t: 0.0, poses: vec![([0.0; 3], [0.0; 4]); l.links] };
        for _ in 0..self.pose_samples {
            p.t = get(&mut r)?;
            for (x, q) in p.poses.iter_mut() {
                for v in x.iter_mut().chain(q.iter_mut()) {
                    *v = get(&mut r)?;
                }
            }
            on_pose(&p)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replays_bit_for_bit_with_the_decimated_columns_nan() {
        let mut s = Spool::new(3, vec![1], 2, 1).unwrap();
        let rows: Vec<[f64; 3]> = (0..5).map(|k| [k as f64, -(k as f64) - 0.1, 1.0 / 3.0 + k as f64]).collect();
        for (k, r) in rows.iter().enumerate() {
            s.row(k as f64 * 1e-3, r).unwrap();
        }
        s.pose(&PoseSample { t: 0.5, poses: vec![([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0])] }).unwrap();
        assert!(s.row(0.0, &[1.0]).is_err());
        assert!(s.pose(&PoseSample { t: 0.0, poses: vec![] }).is_err());
        let log = s.finish().unwrap();
        assert_eq!((log.ticks, log.pose_samples), (5, 1));
        let (mut got, mut poses) = (Vec::new(), Vec::new());
        // Replayed twice: the log rewinds.
        for _ in 0..2 {
            got.clear();
            poses.clear();
            log.rows(|t, r| {
                got.push((t, r.to_vec()));
                Ok(())
            })
            .unwrap();
            log.poses(|p| {
                poses.push(p.clone());
                Ok(())
            })
            .unwrap();
        }
        assert_eq!(got.len(), 5);
        for (k, (t, r)) in got.iter().enumerate() {
            assert_eq!(t.to_bits(), (k as f64 * 1e-3).to_bits());
            assert_eq!(r[1].to_bits(), rows[k][1].to_bits());
            if k % 2 == 0 {
                assert_eq!(r[0].to_bits(), rows[k][0].to_bits());
                assert_eq!(r[2].to_bits(), rows[k][2].to_bits());
            } else {
                assert!(r[0].is_nan() && r[2].is_nan());
            }
        }
        assert_eq!(poses, vec![PoseSample { t: 0.5, poses: vec![([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 1.0])] }]);
    }
}
