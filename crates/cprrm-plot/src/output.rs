//! Output helpers: atomic file writes, output directories and their locks.
//!
//! Every figure and report goes through [`atomic_write`] (or
//! [`atomic_write_with`]), so a reader never sees a half-written file and an
//! interrupted run never leaves a truncated one under the final name.
//!
//! A run holds an [`OutDirLock`] on its output directory while it writes, so
//! two runs into one directory cannot mix their files: the second refuses
//! with a one-line error naming the lock. Taking the lock also removes the
//! temporary files that killed runs left behind ([`remove_stale_temps`]).

use cprrm::sim::Trace;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{anyhow, Context, Result};

/// Counter that keeps temporary names unique across threads of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write `text` to standard output. A closed pipe (`cprrm ... | head`)
/// ends the program quietly with status 0, as command-line tools do; any
/// other failure (a full device) is an error naming standard output.
///
/// # Errors
/// If standard output cannot be written for another reason than a closed
/// pipe.
pub fn emit(text: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(e).context("cannot write to standard output"),
    }
}

/// Create `dir` and its parents if they do not exist yet.
///
/// # Errors
/// If the directory cannot be created, or `dir` exists but is not a directory;
/// the message names the directory.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    if dir.as_os_str().is_empty() {
        return Ok(());
    }
    if dir.exists() && !dir.is_dir() {
        return Err(anyhow!(
            "output directory {} exists but is not a directory",
            dir.display()
        ));
    }
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// Write `bytes` to `path` atomically: write a temporary file in the same
/// directory, then rename it over `path`. The temporary file is removed on
/// error. The parent directory must exist.
///
/// # Errors
/// If the temporary file cannot be created or written, or the rename fails;
/// the message names `path`.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic_write_with(path, "", |tmp| {
        let mut f = OpenOptions::new()
            .write(true)
            .truncate(true)
            .open(tmp)
            .with_context(|| format!("cannot open temporary file {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.flush()?;
        Ok(())
    })
}

/// The general form of [`atomic_write`]: `fill` writes the content to a
/// temporary path (created empty beforehand, in the same directory as
/// `path`, whose name ends in `suffix`, e.g. `".png"` for writers that choose
/// the format by extension); the temporary file is then renamed over `path`.
/// On any error the temporary file is removed.
///
/// # Errors
/// If the temporary file cannot be created, `fill` fails, or the rename
/// fails; the message names `path`.
pub fn atomic_write_with(
    path: &Path,
    suffix: &str,
    fill: impl FnOnce(&Path) -> Result<()>,
) -> Result<()> {
    let tmp = create_temp_beside(path, suffix)?;
    let result = fill(&tmp).and_then(|()| {
        fs::rename(&tmp, path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
    });
    if result.is_err() {
        // Best effort: the original error is the one worth reporting.
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("cannot write {}", path.display()))
}

/// Create a fresh, empty temporary file next to `path`; return its path.
fn create_temp_beside(path: &Path, suffix: &str) -> Result<PathBuf> {
    let file_name = path
        .file_name()
        .ok_or_else(|| anyhow!("{} has no file name", path.display()))?
        .to_string_lossy();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(anyhow!(
            "cannot write {}: directory {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    let pid = std::process::id();
    for _ in 0..100 {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{file_name}.tmp-{pid}-{n}{suffix}"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => {
                drop::<File>(f);
                return Ok(tmp);
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(e).with_context(|| {
                    format!(
                        "cannot create a temporary file in {} for {}",
                        dir.display(),
                        path.display()
                    )
                })
            }
        }
    }
    Err(anyhow!(
        "cannot find a free temporary file name in {} for {}",
        dir.display(),
        path.display()
    ))
}

/// Name of the lock file a run holds in its output directory.
pub const LOCK_FILE: &str = ".cprrm.lock";
/// Name of the short-lived lock that serialises taking over a stale
/// [`LOCK_FILE`].
const TAKEOVER_FILE: &str = ".cprrm.lock.takeover";

/// The identity of a process as a lock records it: its PID, on Linux its
/// start time (clock ticks since boot, field 22 of `/proc/PID/stat`), so
/// that a PID reused by another process does not keep a stale lock alive,
/// and its host name, so that a run on another machine sharing the
/// directory (a cluster's network file system) is never judged dead from
/// this machine's process table. The file holds one line,
/// `PID START HOST` (`-` for an unknown start time or host).
#[derive(Debug, Clone, PartialEq, Eq)]
struct Holder {
    pid: u32,
    start: Option<u64>,
    host: Option<String>,
}

impl Holder {
    fn me() -> Self {
        let pid = std::process::id();
        Self {
            pid,
            start: process_start(pid),
            host: host_name(),
        }
    }

    fn parse(text: &str) -> Option<Self> {
        let mut it = text.split_whitespace();
        let pid = it.next()?.parse().ok()?;
        let start = it.next().and_then(|s| s.parse().ok());
        let host = it.next().filter(|h| *h != "-").map(str::to_string);
        Some(Self { pid, start, host })
    }

    fn line(&self) -> String {
        let start = self
            .start
            .map_or_else(|| "-".to_string(), |t| t.to_string());
        format!(
            "{} {start} {}\n",
            self.pid,
            self.host.as_deref().unwrap_or("-")
        )
    }

    /// Whether the process that wrote this record still runs: `Some(false)`
    /// only when that is known (Linux, `/proc`, the same host); `None` where
    /// it cannot be told (another host, no `/proc`).
    fn alive(&self) -> Option<bool> {
        if self.host.is_some() && self.host != host_name() {
            return None;
        }
        match pid_alive(self.pid) {
            Some(true) => match (self.start, process_start(self.pid)) {
                (Some(a), Some(b)) => Some(a == b),
                _ => Some(true),
            },
            other => other,
        }
    }

    /// `process P` or `process P on host H` (another host).
    fn describe(&self) -> String {
        match &self.host {
            Some(h) if Some(h) != host_name().as_ref() => {
                format!("process {} on host {h}", self.pid)
            }
            _ => format!("process {}", self.pid),
        }
    }
}

/// This machine's host name (Linux: `/proc/sys/kernel/hostname`; else the
/// `HOSTNAME` or `COMPUTERNAME` variable), without white space.
fn host_name() -> Option<String> {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.split_whitespace().collect::<Vec<_>>().join("_"))
        .filter(|h| !h.is_empty())
}

/// Whether process `pid` exists: from `/proc/PID` where `/proc` is mounted
/// (Linux); `None` elsewhere.
pub fn pid_alive(pid: u32) -> Option<bool> {
    if !Path::new("/proc/self").exists() {
        return None;
    }
    Some(Path::new(&format!("/proc/{pid}")).exists())
}

/// Start time of process `pid` in clock ticks since boot (Linux).
fn process_start(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// An exclusive claim on an output directory, held for the length of a run
/// and released when dropped: the file [`LOCK_FILE`], created with
/// `create_new` and holding the run's PID.
///
/// A second run into the same directory refuses with a one-line error that
/// names the lock file and its holder. A lock left by a run that was killed
/// (its PID no longer runs, checked in `/proc` on Linux) is taken over;
/// where liveness cannot be checked, the error says to remove the file.
#[derive(Debug)]
pub struct OutDirLock {
    path: PathBuf,
    holder: Holder,
    removed_temps: usize,
}

impl OutDirLock {
    /// Create `dir` if needed, lock it, and remove the temporary files of
    /// dead runs in it ([`remove_stale_temps`]).
    ///
    /// # Errors
    /// If the directory cannot be created, another live run holds it, or the
    /// lock file cannot be written; the message names the lock file.
    pub fn acquire(dir: &Path) -> Result<Self> {
        ensure_dir(dir)?;
        let base = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        let path = base.join(LOCK_FILE);
        let me = Holder::me();
        // A few rounds: a stale lock is taken over, then created anew.
        for _ in 0..50 {
            match create_with(&path, &me.line()) {
                Ok(()) => {
                    let removed_temps = remove_stale_temps(base).unwrap_or(0);
                    return Ok(Self {
                        path,
                        holder: me,
                        removed_temps,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => {
                    return Err(e)
                        .with_context(|| format!("cannot create the lock file {}", path.display()))
                }
            }
            let text = fs::read_to_string(&path).unwrap_or_default();
            let holder = Holder::parse(&text);
            match holder.as_ref().map(Holder::alive) {
                Some(Some(false)) => take_over(base, &path, &text)?,
                Some(None) => {
                    return Err(anyhow!(
                        "output directory {} is locked by {} ({}): remove the lock file if no cprrm run is writing there",
                        base.display(),
                        holder.map_or_else(String::new, |h| h.describe()),
                        path.display()
                    ))
                }
                Some(Some(true)) => {
                    return Err(anyhow!(
                        "output directory {} is in use by another cprrm run ({}, lock file {}): wait for it to finish or choose another output directory",
                        base.display(),
                        holder.map_or_else(String::new, |h| h.describe()),
                        path.display()
                    ))
                }
                // Empty or unreadable: a run between create and write (a
                // moment), or a run killed in that instant: stale once it
                // is older than a run could take to write its PID.
                None if is_file_older_than(&path, STALE_UNREADABLE_S) => {
                    take_over(base, &path, &text)?
                }
                None => std::thread::sleep(std::time::Duration::from_millis(20)),
            }
        }
        Err(anyhow!(
            "cannot lock output directory {}: the lock file {} stays unreadable; remove it if no cprrm run is writing there",
            base.display(),
            path.display()
        ))
    }

    /// Path of the lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How many stale temporary files taking the lock removed.
    pub fn removed_temps(&self) -> usize {
        self.removed_temps
    }
}

impl Drop for OutDirLock {
    fn drop(&mut self) {
        // Remove only our own lock (best effort).
        let ours = fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| Holder::parse(&t))
            .is_some_and(|h| h == self.holder);
        if ours {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Age \[s\] after which a lock file without a readable PID is stale.
const STALE_UNREADABLE_S: u64 = 10;

/// Whether `path` is a regular file last modified more than `secs` ago.
fn is_file_older_than(path: &Path, secs: u64) -> bool {
    fs::metadata(path)
        .ok()
        .filter(fs::Metadata::is_file)
        .and_then(|m| m.modified().ok())
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age.as_secs() > secs)
}

/// Create `path` with `create_new` and write `text` into it.
fn create_with(path: &Path, text: &str) -> std::io::Result<()> {
    let mut f = OpenOptions::new().write(true).create_new(true).open(path)?;
    f.write_all(text.as_bytes())?;
    f.flush()
}

/// Remove the stale lock at `path` (whose content was `seen`), serialised by
/// a takeover lock so that two runs cannot both remove it and one of them
/// then remove the other's fresh lock.
fn take_over(dir: &Path, path: &Path, seen: &str) -> Result<()> {
    let guard = dir.join(TAKEOVER_FILE);
    let me = Holder::me();
    match create_with(&guard, &me.line()) {
        Ok(()) => {
            // Under the takeover lock, the lock can only change by its owner
            // (dead) or by a fresh `create_new` after a removal (ours).
            if fs::read_to_string(path).ok().as_deref() == Some(seen) {
                let _ = fs::remove_file(path);
            }
            let _ = fs::remove_file(&guard);
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            let other = fs::read_to_string(&guard)
                .ok()
                .and_then(|t| Holder::parse(&t));
            if other.and_then(|h| h.alive()) == Some(false) {
                // A run killed within its takeover.
                let _ = fs::remove_file(&guard);
            } else {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            Ok(())
        }
        Err(e) => Err(e).with_context(|| format!("cannot create {}", guard.display())),
    }
}

/// The PID in a temporary file name of [`atomic_write`]
/// (`.NAME.tmp-PID-N[SUFFIX]`), if `name` is one.
fn temp_pid(name: &str) -> Option<u32> {
    if !name.starts_with('.') {
        return None;
    }
    let rest = &name[name.rfind(".tmp-")? + ".tmp-".len()..];
    let (pid, tail) = rest.split_once('-')?;
    let n_len = tail.bytes().take_while(u8::is_ascii_digit).count();
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) || n_len == 0 {
        return None;
    }
    pid.parse().ok()
}

/// Remove the temporary files (`.NAME.tmp-PID-N...`) that runs killed
/// mid-write left in `dir`: those whose PID no longer runs, checked in
/// `/proc` (Linux; elsewhere nothing is removed). Files of this process
/// are removed too: call this before the run writes, under its
/// [`OutDirLock`]. Returns how many were removed.
///
/// # Errors
/// If `dir` cannot be listed.
pub fn remove_stale_temps(dir: &Path) -> Result<usize> {
    let me = std::process::id();
    let mut removed = 0;
    let entries =
        fs::read_dir(dir).with_context(|| format!("cannot list directory {}", dir.display()))?;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(temp_pid) else {
            continue;
        };
        let stale = pid == me || pid_alive(pid) == Some(false);
        let is_file = entry.file_type().is_ok_and(|t| t.is_file());
        if stale && is_file && fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    Ok(removed)
}

/// The exact column order of trace.csv.
pub const TRACE_HEADER: &str = "t,x,y,z,x_ref,y_ref,z_ref,vx,vy,vz,vx_ref,vy_ref,vz_ref,vc,vc_ref,\
theta1,theta2,theta3,theta1_ref,theta2_ref,theta3_ref,\
omega1,omega2,omega3,omega1_ref,omega2_ref,omega3_ref,\
u1,u2,u3,i1,i2,i3,M1,M2,M3,M1_ref,M2_ref,M3_ref,T1,T2,T3,\
R1,R2,R3,dR1,dR2,dR3,lw1,lw2,lw3,dlw1,dlw2,dlw3,gamma1,gamma2,gamma3,\
region1,region2,region3";

/// Append `v` to `s` as trace.csv writes numbers: the shortest text that
/// reads back to the same `f64`, in ryu's form (`0.001`, `1e-7`,
/// `1.5e16`, `3.0`), -0.0 as `0.0`, and non-finite values (never produced by
/// a completed sample) as `nan`, `inf` or `-inf`. Formatted by zmij, which
/// prints ryu's text at about half its cost (the test
/// `numbers_are_ryus_text` checks it bit pattern by bit pattern).
pub fn push_number(s: &mut String, buf: &mut zmij::Buffer, v: f64) {
    if v.is_finite() {
        // `+ 0.0` turns -0.0 into 0.0.
        let text = buf.format_finite(v + 0.0);
        // zmij writes a positive exponent as `e+16`, ryu as `e16`; only
        // magnitudes of 1e16 and more have one.
        match (v.abs() >= 1e16).then(|| text.split_once("e+")).flatten() {
            Some((mantissa, exponent)) => {
                s.push_str(mantissa);
                s.push('e');
                s.push_str(exponent);
            }
            None => s.push_str(text),
        }
    } else if v.is_nan() {
        s.push_str("nan");
    } else if v > 0.0 {
        s.push_str("inf");
    } else {
        s.push_str("-inf");
    }
}

/// The trace as CSV text, with the library's columns
/// ([`Trace::names`]: for a 3-cable point mass the [`TRACE_HEADER`]; a 6-DOF
/// platform's has the orientation columns after `vc_ref`), SI units;
/// floats in shortest round-trip form.
pub fn trace_csv(trace: &Trace) -> String {
    let n = trace.n_cables();
    let mut s = String::with_capacity(64 + trace.samples.len() * (260 + 280 * n));
    let header: Vec<String> = trace.names().into_iter().map(|(name, _)| name).collect();
    s.push_str(&header.join(","));
    s.push('\n');
    let mut buf = zmij::Buffer::new();
    let mut num = |s: &mut String, v: f64| push_number(s, &mut buf, v);
    for x in &trace.samples {
        num(&mut s, x.t);
        for arr in [&x.p, &x.p_ref, &x.v, &x.v_ref] {
            for &v in arr {
                s.push(',');
                num(&mut s, v);
            }
        }
        for v in [x.vc, x.vc_ref] {
            s.push(',');
            num(&mut s, v);
        }
        if let Some(o) = &x.orientation {
            for arr in [&o.angles, &o.angles_ref, &o.w, &o.w_ref] {
                for &v in arr {
                    s.push(',');
                    num(&mut s, v);
                }
            }
        }
        for arr in [
            &x.theta,
            &x.theta_ref,
            &x.omega,
            &x.omega_ref,
            &x.u,
            &x.i,
            &x.m,
            &x.m_ref,
            &x.tension,
            &x.r,
            &x.dr_dt,
            &x.lw,
            &x.dlw_dt,
            &x.gamma,
        ] {
            for &v in arr {
                s.push(',');
                num(&mut s, v);
            }
        }
        for r in &x.region {
            s.push(',');
            s.push_str(r.as_str());
        }
        s.push('\n');
    }
    s
}

#[cfg(test)]
pub(crate) fn scratch_dir(name: &str) -> PathBuf {
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir =
        std::env::temp_dir().join(format!("cprrm-plot-test-{name}-{}-{n}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text of trace.csv before zmij: ryu's, -0.0 as 0.0, non-finite
    /// values as std prints them, in lower case.
    fn ryu_text(v: f64) -> String {
        if v.is_finite() {
            ryu::Buffer::new().format_finite(v + 0.0).to_string()
        } else {
            format!("{v}").to_lowercase()
        }
    }

    fn number(v: f64) -> String {
        let mut s = String::new();
        push_number(&mut s, &mut zmij::Buffer::new(), v);
        s
    }

    #[test]
    fn numbers_are_ryus_text() {
        let mut special = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            1e-7,
            1e15,
            1e16,
            1e17,
            9007199254740992.0,
            9007199254740993.0,
            123456789012345680.0,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            f64::from_bits(1),
            f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Every power of ten and its neighbours, integers and halves.
        for e in -324..=308 {
            let p = format!("1e{e}").parse::<f64>().unwrap();
            special.extend([
                p,
                -p,
                f64::from_bits(p.to_bits() + 1),
                f64::from_bits(p.to_bits().saturating_sub(1)),
            ]);
        }
        for k in 0..2000i64 {
            special.extend([
                k as f64,
                -(k as f64),
                k as f64 + 0.5,
                (k * 1_000_003) as f64 * 1e10,
            ]);
        }
        // Random bit patterns (all exponents, subnormals included) and
        // random values of the magnitudes a trace holds.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for _ in 0..300_000 {
            special.push(f64::from_bits(next()));
            let m = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let e = (next() % 40) as i32 - 20;
            special.push(m * 10f64.powi(e));
            special.push(f64::from_bits(next() & 0x800f_ffff_ffff_ffff));
        }
        for v in special {
            assert_eq!(number(v), ryu_text(v), "bits {:#018x}", v.to_bits());
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]
        #[test]
        fn any_bit_pattern_prints_ryus_text(bits in proptest::prelude::any::<u64>()) {
            let v = f64::from_bits(bits);
            proptest::prop_assert_eq!(number(v), ryu_text(v));
        }
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn atomic_write_replaces_content_and_leaves_no_temp_file() {
        let dir = scratch_dir("atomic");
        let target = dir.join("out.txt");
        atomic_write(&target, b"first version, longer").unwrap();
        atomic_write(&target, b"second").unwrap();
        assert_eq!(fs::read(&target).unwrap(), b"second");
        assert_eq!(entries(&dir), vec!["out.txt".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_into_missing_directory_names_the_path() {
        let dir = scratch_dir("missing");
        let target = dir.join("no-such-dir").join("out.txt");
        let err = atomic_write(&target, b"x").unwrap_err();
        let msg = format!("{err:#}");
        assert!(msg.contains(&target.display().to_string()), "{msg}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failing_fill_removes_the_temp_file_and_keeps_the_old_content() {
        let dir = scratch_dir("fill");
        let target = dir.join("fig.png");
        atomic_write(&target, b"old").unwrap();
        let err = atomic_write_with(&target, ".png", |tmp| {
            fs::write(tmp, b"partial")?;
            Err(anyhow!("renderer failed"))
        })
        .unwrap_err();
        assert!(format!("{err:#}").contains("renderer failed"));
        assert_eq!(fs::read(&target).unwrap(), b"old");
        assert_eq!(entries(&dir), vec!["fig.png".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn ensure_dir_creates_nested_and_rejects_files() {
        let dir = scratch_dir("ensure");
        let nested = dir.join("a").join("b");
        ensure_dir(&nested).unwrap();
        assert!(nested.is_dir());
        let file = dir.join("plain");
        fs::write(&file, b"").unwrap();
        let msg = format!("{:#}", ensure_dir(&file).unwrap_err());
        assert!(msg.contains(&file.display().to_string()), "{msg}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn temp_names_are_recognised() {
        assert_eq!(temp_pid(".trace.csv.tmp-123-4"), Some(123));
        assert_eq!(temp_pid(".fig03_speed.png.tmp-77-0.png"), Some(77));
        assert_eq!(temp_pid("trace.csv.tmp-123-4"), None);
        assert_eq!(temp_pid(".a.tmp-x-4"), None);
        assert_eq!(temp_pid(".a.tmp-12-"), None);
        assert_eq!(temp_pid(".cprrm.lock"), None);
    }

    /// A PID that does not run: above the kernel's `pid_max` (at most 2^22).
    const DEAD_PID: u32 = 4_194_999;

    #[test]
    fn stale_temps_of_dead_runs_are_removed_and_live_ones_kept() {
        let dir = scratch_dir("stale");
        // Precondition: liveness can be told here, and DEAD_PID is dead.
        assert_eq!(pid_alive(DEAD_PID), Some(false), "needs /proc");
        let dead = format!(".trace.csv.tmp-{DEAD_PID}-3");
        let dead_png = format!(".fig05_theta.png.tmp-{DEAD_PID}-9.png");
        // PID 1 runs (init); its file is not ours to remove.
        let live = ".summary.json.tmp-1-0".to_string();
        for n in [&dead, &dead_png, &live] {
            fs::write(dir.join(n), vec![0u8; 1000]).unwrap();
        }
        fs::write(dir.join("trace.csv"), b"t\n").unwrap();
        assert_eq!(remove_stale_temps(&dir).unwrap(), 2);
        assert_eq!(entries(&dir), vec![live, "trace.csv".to_string()]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn lock_refuses_a_live_holder_takes_over_a_dead_one_and_is_released() {
        let dir = scratch_dir("lock");
        fs::write(dir.join(format!(".x.tmp-{DEAD_PID}-0")), b"left by kill -9").unwrap();
        {
            let lock = OutDirLock::acquire(&dir).unwrap();
            assert_eq!(lock.removed_temps(), 1);
            let text = fs::read_to_string(lock.path()).unwrap();
            assert!(
                text.starts_with(&format!("{} ", std::process::id())),
                "{text}"
            );
            // A second claim (as a second run would) is refused in one line.
            let err = format!("{:#}", OutDirLock::acquire(&dir).unwrap_err());
            assert!(err.contains(LOCK_FILE) && err.contains("in use"), "{err}");
            assert!(!err.contains('\n'), "{err}");
        }
        assert_eq!(entries(&dir), Vec::<String>::new(), "lock released");
        // A lock of a dead process (kill -9) is taken over.
        fs::write(dir.join(LOCK_FILE), format!("{DEAD_PID} 12345\n")).unwrap();
        let lock = OutDirLock::acquire(&dir).unwrap();
        let text = fs::read_to_string(lock.path()).unwrap();
        assert!(
            text.starts_with(&format!("{} ", std::process::id())),
            "{text}"
        );
        // A live PID with another start time is a reused PID: stale too.
        drop(lock);
        fs::write(dir.join(LOCK_FILE), "1 0\n").unwrap();
        let init_start = process_start(1);
        if init_start.is_some_and(|t| t != 0) {
            drop(OutDirLock::acquire(&dir).unwrap());
        }
        // PID 1 as recorded (no start time): live, refused.
        fs::write(dir.join(LOCK_FILE), "1\n").unwrap();
        assert!(OutDirLock::acquire(&dir).is_err());
        // A dead PID on another host: that host's process table decides,
        // so the lock is refused, naming the host.
        fs::write(dir.join(LOCK_FILE), format!("{DEAD_PID} 5 another-node\n")).unwrap();
        let err = format!("{:#}", OutDirLock::acquire(&dir).unwrap_err());
        assert!(
            err.contains("on host another-node") && err.contains("remove"),
            "{err}"
        );
        // The same dead PID on this host: stale.
        let here = Holder {
            pid: DEAD_PID,
            start: Some(5),
            host: host_name(),
        };
        fs::write(dir.join(LOCK_FILE), here.line()).unwrap();
        drop(OutDirLock::acquire(&dir).unwrap());
        // Garbage, fresh: refused with a hint after a moment; old: stale.
        fs::write(dir.join(LOCK_FILE), "not a pid").unwrap();
        let err = format!("{:#}", OutDirLock::acquire(&dir).unwrap_err());
        assert!(err.contains("remove it"), "{err}");
        let old = std::time::SystemTime::now() - std::time::Duration::from_secs(60);
        fs::File::options()
            .write(true)
            .open(dir.join(LOCK_FILE))
            .unwrap()
            .set_modified(old)
            .unwrap();
        drop(OutDirLock::acquire(&dir).unwrap());
        fs::remove_dir_all(&dir).unwrap();
    }
}
