//! The Rust mirror and the C header agree field by field: every struct's size, alignment
//! and field offsets, every enum type's size, and every enum constant and version. The
//! header is compiled into a small program that prints what C sees; each number is compared
//! with what `tines_abi` lays out.

use std::collections::HashMap;
use std::process::Command;

/// What the C compiler says, as `key value` lines keyed `size:S`, `align:S`, `off:S.f`,
/// `const:NAME`.
fn c_view() -> HashMap<String, i64> {
    let mut c = String::from(
        "#include <stdio.h>\n#include <stddef.h>\n#include \"tines_plugin.h\"\nint main(void) {\n",
    );
    for s in tines_abi::layout_table() {
        let n = s.name;
        c.push_str(&format!(
            "    printf(\"size:{n} %zu\\n\", sizeof({n}));\n    printf(\"align:{n} %zu\\n\", _Alignof({n}));\n"
        ));
        for (f, _) in &s.fields {
            c.push_str(&format!(
                "    printf(\"off:{n}.{f} %zu\\n\", offsetof({n}, {f}));\n"
            ));
        }
    }
    for (n, _) in tines_abi::enum_type_sizes() {
        c.push_str(&format!("    printf(\"size:{n} %zu\\n\", sizeof({n}));\n"));
    }
    for (n, _) in tines_abi::constant_table() {
        c.push_str(&format!(
            "    printf(\"const:{n} %lld\\n\", (long long)({n}));\n"
        ));
    }
    c.push_str("    return 0;\n}\n");
    let dir = tines_scratch::fresh("layout");
    let src = dir.join("layout.c");
    let exe = dir.join("layout");
    std::fs::write(&src, c).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let st = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I", tines_abi::HEADER_DIR])
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .status()
        .expect("a C compiler (cc)");
    assert!(st.success(), "the header compiles");
    let out = Command::new(&exe).output().unwrap();
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let (k, v) = l.split_once(' ').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect()
}

#[test]
fn rust_and_c_agree_on_every_struct_field_and_constant() {
    let c = c_view();
    let mut checked = 0;
    let mut check = |key: String, rust: i64| {
        assert_eq!(
            c.get(&key),
            Some(&rust),
            "{key}: Rust {rust}, C {:?}",
            c.get(&key)
        );
        checked += 1;
    };
    for s in tines_abi::layout_table() {
        check(format!("size:{}", s.name), s.size as i64);
        check(format!("align:{}", s.name), s.align as i64);
        for (f, off) in &s.fields {
            check(format!("off:{}.{f}", s.name), *off as i64);
        }
    }
    for (n, size) in tines_abi::enum_type_sizes() {
        check(format!("size:{n}"), size as i64);
    }
    for (n, v) in tines_abi::constant_table() {
        check(format!("const:{n}"), v);
    }
    assert!(checked > 200, "only {checked} numbers compared");
}
