//! A small flag parser: `--flag VALUE`, `--flag=VALUE`, `--switch`, positionals.
//! The command needs a handful of flags; a parser crate would cost more build time
//! on a 2-core machine than it saves.

use std::collections::HashMap;

pub struct Args {
    pub positional: Vec<String>,
    /// `--NAME VALUE` flags not known to the command: config overrides, checked later.
    pub extra: Vec<(String, String)>,
    values: HashMap<String, Vec<String>>,
    switches: Vec<String>,
}

impl Args {
    /// `valued` lists the flags that take a value; `switches` those that do not.
    pub fn parse(argv: &[String], valued: &[&str], switches: &[&str]) -> Result<Self, String> {
        let mut a = Args {
            positional: vec![],
            extra: vec![],
            values: HashMap::new(),
            switches: vec![],
        };
        let mut it = argv.iter();
        while let Some(arg) = it.next() {
            if let Some(flag) = arg.strip_prefix("--") {
                let (name, inline) = match flag.split_once('=') {
                    Some((n, v)) => (n, Some(v.to_string())),
                    None => (flag, None),
                };
                if valued.contains(&name) {
                    let v = match inline {
                        Some(v) => v,
                        None => it
                            .next()
                            .cloned()
                            .ok_or_else(|| format!("--{name} needs a value"))?,
                    };
                    a.values.entry(name.to_string()).or_default().push(v);
                } else if switches.contains(&name) {
                    a.switches.push(name.to_string());
                } else if valued.contains(&"set") {
                    // Commands that take config overrides accept `--NAME VALUE` for flags the
                    // config declares; the session checks them against it.
                    let v = match inline {
                        Some(v) => v,
                        None => it.next().cloned().ok_or_else(|| {
                            format!("--{name} needs a value (or is not a flag: see tines help)")
                        })?,
                    };
                    a.extra.push((name.to_string(), v));
                } else {
                    let mut known: Vec<String> = valued
                        .iter()
                        .chain(switches)
                        .map(|f| format!("--{f}"))
                        .collect();
                    known.sort();
                    return Err(format!(
                        "unknown flag --{name} (known: {})",
                        known.join(", ")
                    ));
                }
            } else {
                a.positional.push(arg.clone());
            }
        }
        Ok(a)
    }

    /// The last value given for `--name`.
    pub fn value(&self, name: &str) -> Option<&str> {
        self.values
            .get(name)
            .and_then(|v| v.last())
            .map(String::as_str)
    }

    /// Every value given for a repeatable `--name`.
    pub fn values(&self, name: &str) -> Vec<&str> {
        self.values
            .get(name)
            .map(|v| v.iter().map(String::as_str).collect())
            .unwrap_or_default()
    }

    pub fn switch(&self, name: &str) -> bool {
        self.switches.iter().any(|s| s == name)
    }

    pub fn parsed<T: std::str::FromStr>(&self, name: &str) -> Result<Option<T>, String> {
        match self.value(name) {
            None => Ok(None),
            Some(v) => v
                .parse()
                .map(Some)
                .map_err(|_| format!("--{name}: cannot read `{v}`")),
        }
    }

    pub fn one_file(&self, what: &str) -> Result<&str, String> {
        match self.positional.as_slice() {
            [f] => Ok(f),
            [] => Err(format!("missing {what}")),
            _ => Err(format!(
                "expected one {what}, got {}",
                self.positional.len()
            )),
        }
    }
}
