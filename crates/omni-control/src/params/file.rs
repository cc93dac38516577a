//! Parameter files: `NAME = value` lines, `#` comments. A bad file is
//! reported with its line and changes nothing (a name set twice too);
//! saving writes a temporary file of its own and renames it over the old one.

use std::path::Path;

use super::{ParamError, Params};

impl Params {
    /// The registry as a parameter file.
    pub fn to_text(&self) -> String {
        let mut out = String::from("# omni-sitl parameters: NAME = value\n");
        for (s, v) in self.iter() {
            let unit = if s.unit.is_empty() {
                String::new()
            } else {
                format!(" [{}]", s.unit)
            };
            out += &format!("{} = {}  # {}{}\n", s.name, v, s.description, unit);
        }
        out
    }

    /// Applies a parameter file: all of it, or (on any bad line) none of it.
    pub fn apply_text(&mut self, src: &str, origin: &str) -> Result<usize, ParamError> {
        let mut staged = self.clone();
        let mut count = 0;
        let mut seen: Vec<(String, usize)> = Vec::new();
        for (n, raw) in src.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |message: String| ParamError::File {
                origin: origin.into(),
                line: n + 1,
                message,
            };
            let (name, value) = line
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `NAME = value`, got `{line}`")))?;
            let (name, value) = (name.trim(), value.trim());
            let v: f64 = value
                .parse()
                .map_err(|_| bad(format!("`{name}`: `{value}` is not a number")))?;
            staged.set_named(name, v).map_err(|e| bad(e.to_string()))?;
            if let Some((_, first)) = seen.iter().find(|(s, _)| s == name) {
                return Err(bad(format!(
                    "`{name}` is set again (first on line {first})"
                )));
            }
            seen.push((name.to_string(), n + 1));
            count += 1;
        }
        *self = staged;
        Ok(count)
    }

    /// Loads a parameter file (all or nothing).
    pub fn load(&mut self, path: &Path) -> Result<usize, ParamError> {
        let src = std::fs::read_to_string(path)
            .map_err(|e| ParamError::Io(format!("cannot read {}: {e}", path.display())))?;
        self.apply_text(&src, &path.display().to_string())
    }

    /// Saves atomically: a temporary file beside the target, synced, renamed.
    pub fn save(&self, path: &Path) -> Result<(), ParamError> {
        use std::io::Write;
        let io =
            |e: std::io::Error| ParamError::Io(format!("cannot write {}: {e}", path.display()));
        let (tmp, mut file) = temporary_beside(path).map_err(io)?;
        let written = file
            .write_all(self.to_text().as_bytes())
            .and_then(|_| file.sync_all())
            .and_then(|_| std::fs::rename(&tmp, path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        written.map_err(io)
    }
}

/// A new file beside `path` that no one else uses: `.NAME.PID-K.tmp`,
/// created exclusively (never an existing file, whatever its name).
fn temporary_beside(path: &Path) -> std::io::Result<(std::path::PathBuf, std::fs::File)> {
    let name = path
        .file_name()
        .map_or_else(|| "params".into(), |n| n.to_string_lossy());
    let mut k = 0u32;
    loop {
        let tmp = path.with_file_name(format!(".{name}.{}-{k}.tmp", std::process::id()));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && k < 1000 => k += 1,
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::*;

    #[test]
    fn names_fit_mavlink_and_defaults_are_in_range() {
        for s in SPECS {
            assert!(s.name.len() <= 16, "{}", s.name);
            assert!(s.min <= s.default && s.default <= s.max, "{}", s.name);
            assert!(!s.description.is_empty());
        }
        let mut names: Vec<_> = SPECS.iter().map(|s| s.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), SPECS.len(), "unique names");
    }

    #[test]
    fn bad_sets_are_refused_and_change_nothing() {
        let mut p = Params::default();
        let before = p.clone();
        assert!(matches!(
            p.set_named("POS_KP", f64::NAN),
            Err(ParamError::NonFinite { .. })
        ));
        assert!(matches!(
            p.set_named("POS_KP", -1.0),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.set_named("GF_ACTION", 1.5),
            Err(ParamError::NotInteger { .. })
        ));
        assert!(matches!(
            p.set_named("NOPE", 1.0),
            Err(ParamError::Unknown(_))
        ));
        assert_eq!(p, before);
        assert_eq!(p.set(POS_KP, 50.0), Ok(50.0));
        assert_eq!(p.get(POS_KP), 50.0);
        assert_eq!(p.revision(), 1);
    }

    #[test]
    fn files_round_trip_and_bad_files_change_nothing() {
        let mut p = Params::default();
        p.set(MIS_TAKEOFF_ALT, 3.5).unwrap();
        p.set(NAV_DLL_ACT, 2).unwrap();
        let text = p.to_text();
        let mut q = Params::default();
        q.apply_text(&text, "x").unwrap();
        assert_eq!(q.get(MIS_TAKEOFF_ALT), 3.5);
        assert_eq!(q.get(NAV_DLL_ACT), 2);

        let before = q.clone();
        let bad = "MIS_TAKEOFF_ALT = 4.0\nPOS_KP = lots\n";
        let err = q.apply_text(bad, "p.txt").unwrap_err();
        assert_eq!(
            err.to_string(),
            "p.txt, line 2: `POS_KP`: `lots` is not a number"
        );
        let err = q.apply_text("# c\nGF_ACTION = 9\n", "p.txt").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("p.txt, line 2: `GF_ACTION`: 9 is outside"),
            "{err}"
        );
        assert!(q.apply_text("POS_KP 3\n", "p.txt").is_err());
        assert_eq!(q, before, "a bad file changes nothing");

        let dir = std::env::temp_dir().join(format!("omni-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("params.txt");
        q.save(&path).unwrap();
        let mut r = Params::default();
        assert_eq!(r.load(&path).unwrap(), SPECS.len());
        assert_eq!(r.get(MIS_TAKEOFF_ALT), 3.5);
        assert!(!path.with_extension("tmp").exists());
        // An unrelated params.tmp beside it is left alone; a target named
        // x.tmp is written by rename, not in place.
        let unrelated = dir.join("params.tmp");
        std::fs::write(&unrelated, "mine").unwrap();
        q.save(&path).unwrap();
        assert_eq!(std::fs::read_to_string(&unrelated).unwrap(), "mine");
        let tmp_target = dir.join("x.tmp");
        q.save(&tmp_target).unwrap();
        assert_eq!(r.load(&tmp_target).unwrap(), SPECS.len());
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(left.len(), 3, "no temporary left: {left:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_name_set_twice_is_refused_with_both_lines() {
        let mut p = Params::default();
        let err = p
            .apply_text("POS_KP = 3\n# x\nPOS_KP = 4\n", "p.txt")
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "p.txt, line 3: `POS_KP` is set again (first on line 1)"
        );
        assert_eq!(p, Params::default());
    }
}
