//! The Rust mirror and the C header agree on every struct's size (and so, with the
//! field order kept identical, on its layout).

use std::process::Command;

#[test]
fn rust_and_c_layouts_match() {
    let table = tines_abi::layout_table();
    let dir = std::env::temp_dir().join(format!("tines-abi-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut c = String::from("#include <stdio.h>\n#include \"tines_plugin.h\"\nint main(void) {\n");
    for (name, _) in &table {
        c.push_str(&format!(
            "    printf(\"%s %zu\\n\", \"{name}\", sizeof({name}));\n"
        ));
    }
    c.push_str("    return 0;\n}\n");
    let src = dir.join("layout.c");
    let exe = dir.join("layout");
    std::fs::write(&src, c).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let st = Command::new(&cc)
        .arg("-std=c11")
        .arg("-I")
        .arg(tines_abi::HEADER_DIR)
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .status()
        .expect("a C compiler (cc)");
    assert!(st.success(), "the header compiles");
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for ((name, rust), line) in table.iter().zip(text.lines()) {
        let c_size: usize = line.split_whitespace().nth(1).unwrap().parse().unwrap();
        assert_eq!(*rust, c_size, "sizeof({name}): Rust {rust}, C {c_size}");
    }
}
