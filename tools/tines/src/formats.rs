//! `tines schema` and `tines convert`: the ecosystem's formats (see `tines-formats`).

use std::path::Path;

use crate::commands::{everything, Cmd};

/// Writes `text` to `--out FILE`, or to standard output.
fn emit(a: &Cmd, text: &str) -> Result<(), String> {
    match a.value("out") {
        Some(f) => std::fs::write(f, text).map_err(|e| format!("--out {f}: cannot write: {e}")),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

pub(crate) fn cmd_schema(a: &Cmd) -> Result<u8, String> {
    let (session, bad) = everything(a)?;
    for b in bad {
        eprintln!("warning: {b}");
    }
    let schema = tines_formats::schema::tree_schema(&session.registry);
    let text = serde_json::to_string_pretty(&schema).map_err(|e| e.to_string())? + "\n";
    emit(a, &text)?;
    Ok(0)
}

pub(crate) fn cmd_convert(a: &Cmd) -> Result<u8, String> {
    let file = a.value("file").ok_or("convert needs a FILE")?;
    let path = Path::new(file);
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let to = match (a.value("to"), ext) {
        (Some(t), _) => t,
        (None, "xml") => "yaml",
        (None, "yaml" | "yml") => "xml",
        (None, _) => {
            return Err(format!(
                "{file}: cannot tell the format from its ending; say --to yaml or --to xml"
            ))
        }
    };
    let (session, bad) = everything(a)?;
    for b in bad {
        eprintln!("warning: {b}");
    }
    let text = match to {
        "yaml" => {
            let bytes =
                tines_engine::format::read_source(path, tines_engine::format::MAX_FILE_BYTES)
                    .map_err(|e| format!("{file}: cannot read: {e}"))?;
            let xml = String::from_utf8(bytes).map_err(|_| format!("{file}: not UTF-8 text"))?;
            match tines_formats::xml_in::to_yaml(path, &xml, &session.registry) {
                Ok(y) => y,
                Err(diags) => {
                    for d in &diags {
                        eprintln!("{d}");
                    }
                    return Ok(2);
                }
            }
        }
        _ => match tines_formats::xml_out::to_xml(path, &session.registry) {
            Ok(x) => x,
            Err(e) => {
                eprintln!("{e}");
                return Ok(2);
            }
        },
    };
    emit(a, &text)?;
    Ok(0)
}
