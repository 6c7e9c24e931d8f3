//! The one configuration file, `/etc/proprio/proprio.toml`, for every process. rt-loop and the
//! estimator read their own tables with typed, validated structs; the other processes take their
//! settings as command-line options, and [`expand`] turns `--config FILE` into the options of
//! the file's tables: `key = value` in `[fri_bridge]` becomes `--key value` (underscores become
//! dashes; `true` is the bare flag, `false` leaves it out). The `[system]` table (task, prefix)
//! goes to every process. Options from the file come first, so the command line overrides
//! them; an unknown key is refused by the process's own parser, as an unknown option.
//! [`table`] reads one process's own table into its typed struct.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// Why a process's table of the configuration file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The file could not be read.
    #[error("{}: cannot read the configuration: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Not TOML, or not the schema (the message names line and key).
    #[error("{}: {source}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// The parser's error.
        source: toml::de::Error,
    },
}

/// The table `name` of `file` as a `T`; `T::default()` when the file has no such table (the
/// other tables belong to other processes and are not looked at).
pub fn table<T: DeserializeOwned + Default>(file: &Path, name: &str) -> Result<T, TableError> {
    let parse = |source| TableError::Parse {
        file: file.to_path_buf(),
        source,
    };
    let text = std::fs::read_to_string(file).map_err(|source| TableError::Read {
        file: file.to_path_buf(),
        source,
    })?;
    let parsed: toml::Table = toml::from_str(&text).map_err(parse)?;
    match parsed.get(name) {
        Some(section) => section.clone().try_into().map_err(parse),
        None => Ok(T::default()),
    }
}

/// The arguments with `--config FILE` expanded into the options of `tables` of that file.
/// With `keep_config`, `--config FILE` stays for the process's own reading of its table.
pub fn expand(args: &[String], tables: &[&str], keep_config: bool) -> Result<Vec<String>, String> {
    let Some(at) = args.iter().position(|a| a == "--config") else {
        return Ok(args.to_vec());
    };
    let file = args
        .get(at + 1)
        .ok_or_else(|| "--config needs a file".to_string())?;
    let mut expanded = options_of(Path::new(file), tables)?;
    for (i, arg) in args.iter().enumerate() {
        if keep_config || (i != at && i != at + 1) {
            expanded.push(arg.clone());
        }
    }
    Ok(expanded)
}

/// The options the tables `tables` of `file` give, table by table, keys in sorted order.
pub fn options_of(file: &Path, tables: &[&str]) -> Result<Vec<String>, String> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let parsed: toml::Table =
        toml::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
    let mut options = Vec::new();
    for &name in tables {
        let Some(table) = parsed.get(name) else {
            continue;
        };
        let table = table
            .as_table()
            .ok_or_else(|| format!("{}: `{name}` must be a table", file.display()))?;
        for (key, value) in table {
            let flag = format!("--{}", key.replace('_', "-"));
            let text = match value {
                toml::Value::String(s) => Some(s.clone()),
                toml::Value::Integer(n) => Some(n.to_string()),
                toml::Value::Float(x) => Some(x.to_string()),
                toml::Value::Boolean(true) => None,
                toml::Value::Boolean(false) => continue,
                _ => {
                    return Err(format!(
                        "{}: [{name}] {key}: expected a string, a number or a boolean",
                        file.display()
                    ));
                }
            };
            options.push(flag);
            options.extend(text);
        }
    }
    Ok(options)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn tables_become_options_before_the_command_line() {
        let dir = std::env::temp_dir().join(format!("proprio-options-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("proprio.toml");
        std::fs::write(
            &file,
            "[system]\ntask = \"t.toml\"\nprefix = \"lab\"\n[fri_bridge]\nmiss_limit = 20\nallow_non_rt = true\nno_mlock = false\ntorque_share = 0.5\n[rt_loop]\ncpu_core = 1\n",
        )
        .unwrap();
        let given = args(&["--config", file.to_str().unwrap(), "--miss-limit", "5"]);
        let expanded = expand(&given, &["system", "fri_bridge"], false).unwrap();
        assert_eq!(
            expanded,
            args(&[
                "--prefix",
                "lab",
                "--task",
                "t.toml",
                "--allow-non-rt",
                "--miss-limit",
                "20",
                "--torque-share",
                "0.5",
                "--miss-limit",
                "5"
            ])
        );
        let kept = expand(&given, &["system"], true).unwrap();
        assert_eq!(
            &kept[..4],
            &args(&["--prefix", "lab", "--task", "t.toml"])[..]
        );
        assert_eq!(kept[4], "--config");
        assert_eq!(
            expand(&args(&["--seed", "1"]), &["system"], false).unwrap(),
            args(&["--seed", "1"])
        );
        std::fs::write(&file, "[fri_bridge]\nbind = [1, 2]\n").unwrap();
        let err = expand(&given, &["fri_bridge"], false).unwrap_err();
        assert!(err.contains("[fri_bridge] bind"), "{err}");
        let err = expand(
            &args(&["--config", "/nonexistent.toml"]),
            &["system"],
            false,
        )
        .unwrap_err();
        assert!(err.contains("/nonexistent.toml"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_table_is_read_alone_and_an_absent_one_is_the_default() {
        let dir = std::env::temp_dir().join(format!("proprio-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("proprio.toml");
        std::fs::write(
            &file,
            "[rt_loop]\ncpu_core = 1\n[estimator]\nparticles = \"x\"\n",
        )
        .unwrap();
        let ours: toml::Table = table(&file, "rt_loop").unwrap();
        assert_eq!(ours.get("cpu_core"), Some(&toml::Value::Integer(1)));
        let absent: toml::Table = table(&file, "policy_host").unwrap();
        assert!(absent.is_empty());
        let missing = table::<toml::Table>(&dir.join("none.toml"), "rt_loop");
        assert!(
            matches!(missing, Err(TableError::Read { .. })),
            "{missing:?}"
        );
        std::fs::write(&file, "[rt_loop\n").unwrap();
        let broken = table::<toml::Table>(&file, "rt_loop")
            .unwrap_err()
            .to_string();
        assert!(broken.starts_with(file.to_str().unwrap()), "{broken}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
