//! Output helpers: atomic file writes and output directories.
//!
//! Every figure and report goes through [`atomic_write`] (or
//! [`atomic_write_with`]), so a reader never sees a half-written file and an
//! interrupted run never leaves a truncated one under the final name.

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

/// A fresh, empty directory under the system temp directory (tests only).
/// The exact column order of trace.csv.
pub const TRACE_HEADER: &str = "t,x,y,z,x_ref,y_ref,z_ref,vx,vy,vz,vx_ref,vy_ref,vz_ref,vc,vc_ref,\
theta1,theta2,theta3,theta1_ref,theta2_ref,theta3_ref,\
omega1,omega2,omega3,omega1_ref,omega2_ref,omega3_ref,\
u1,u2,u3,i1,i2,i3,M1,M2,M3,M1_ref,M2_ref,M3_ref,T1,T2,T3,\
R1,R2,R3,dR1,dR2,dR3,lw1,lw2,lw3,dlw1,dlw2,dlw3,gamma1,gamma2,gamma3,\
region1,region2,region3";

/// The trace as CSV text, with the library's columns
/// ([`Trace::column_names`]; for 3 cables the [`TRACE_HEADER`]), SI units;
/// floats in shortest round-trip form.
pub fn trace_csv(trace: &Trace) -> String {
    let n = trace.n_cables();
    let mut s = String::with_capacity(64 + trace.samples.len() * (260 + 280 * n));
    let header: Vec<String> = Trace::column_names(n)
        .into_iter()
        .map(|(name, _)| name)
        .collect();
    s.push_str(&header.join(","));
    s.push('\n');
    let mut buf = ryu::Buffer::new();
    // Shortest round-trip form (ryu), as std's `Display` gives, but faster;
    // non-finite values (never produced by a completed sample) as `nan`/`inf`.
    let mut num = |s: &mut String, v: f64| {
        if v.is_finite() {
            // `+ 0.0` turns -0.0 into 0.0.
            s.push_str(buf.format_finite(v + 0.0));
        } else {
            s.push_str(&format!("{v}").to_lowercase());
        }
    };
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
}
