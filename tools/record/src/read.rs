//! Reading a run record back, up to its last complete line.

use std::path::Path;

use crate::format::{NodeDef, Record, SlotDef, FORMAT, VERSION};

/// A run record as read.
#[derive(Clone, Debug, Default)]
pub struct RunRecord {
    pub records: Vec<Record>,
    /// Set when the file ended in a partial line (the run died while writing it).
    pub truncated: bool,
    /// Set when there is no `end` line (the run did not end normally).
    pub unfinished: bool,
}

impl RunRecord {
    pub fn nodes(&self) -> &[NodeDef] {
        self.records
            .iter()
            .find_map(|r| match r {
                Record::Tree { nodes } => Some(nodes.as_slice()),
                _ => None,
            })
            .unwrap_or(&[])
    }

    pub fn slots(&self) -> &[SlotDef] {
        self.records
            .iter()
            .find_map(|r| match r {
                Record::Blackboard { slots } => Some(slots.as_slice()),
                _ => None,
            })
            .unwrap_or(&[])
    }

    /// Parses the text of a record. A line that is not a record is an error naming
    /// it. A last line without its newline is dropped: the run died while writing it,
    /// and everything before it stands.
    pub fn parse(text: &str, name: &str) -> Result<Self, String> {
        let mut out = RunRecord::default();
        let complete = text.ends_with('\n');
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            // The writer ends every record with a newline: a last line without one was
            // cut short, even if what is left parses (a number cut is still a number).
            if i + 1 == lines.len() && !complete {
                out.truncated = true;
                break;
            }
            match serde_json::from_str::<Record>(line) {
                Ok(r) => {
                    if i == 0 {
                        check_header(&r, name)?;
                    }
                    out.records.push(r);
                }
                Err(e) => {
                    if i == 0 {
                        return Err(format!(
                            "{name}:1: not a tines run record (the first line must be its header: {e})"
                        ));
                    }
                    return Err(format!("{name}:{}: not a run-record line: {e}", i + 1));
                }
            }
        }
        if out.records.is_empty() {
            return Err(format!("{name}: empty run record (not even its header)"));
        }
        out.unfinished = !matches!(out.records.last(), Some(Record::End { .. }));
        Ok(out)
    }
}

fn check_header(r: &Record, name: &str) -> Result<(), String> {
    match r {
        Record::Header {
            format, version, ..
        } if format == FORMAT => {
            if *version > VERSION {
                Err(format!(
                    "{name}:1: run record version {version} is newer than this tines reads ({VERSION})"
                ))
            } else {
                Ok(())
            }
        }
        _ => Err(format!(
            "{name}:1: not a tines run record (the header's format must be `{FORMAT}`)"
        )),
    }
}

/// Reads a run record file.
pub fn read(path: &Path) -> Result<RunRecord, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let text = String::from_utf8_lossy(&bytes);
    RunRecord::parse(&text, &path.display().to_string())
}

/// Whether `path` starts like a run record (so `inspect` can take either kind of file).
pub fn is_run_record(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 64];
    let n = std::fs::File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .unwrap_or(0);
    String::from_utf8_lossy(&head[..n]).contains("\"k\":\"header\"")
}
