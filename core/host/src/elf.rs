//! Checks a library file before `dlopen` sees it.
//!
//! The dynamic loader maps a library's segments straight from the file; a segment that
//! ends past the end of a truncated file is mapped anyway, and the first touch of it
//! kills the process with SIGBUS. So the headers are read here, with ordinary file I/O,
//! and every segment and section is checked against the file's size first. A file that is
//! not an ELF shared object for this machine is refused with what it is instead.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

const ET_DYN: u16 = 3;
const PT_LOAD: u32 = 1;
const SHT_NOBITS: u32 = 8;
/// More program headers than any real library has; a garbage count would otherwise make
/// us read a huge table.
const MAX_HEADERS: usize = 1 << 16;

/// The ELF machine code of the CPU this host was built for, if we know it.
fn host_machine() -> Option<(u16, &'static str)> {
    match std::env::consts::ARCH {
        "x86_64" => Some((62, "x86-64")),
        "aarch64" => Some((183, "AArch64")),
        "x86" => Some((3, "x86")),
        "arm" => Some((40, "ARM")),
        "riscv64" => Some((243, "RISC-V")),
        "powerpc64" => Some((21, "PowerPC64")),
        "s390x" => Some((22, "s390")),
        "loongarch64" => Some((258, "LoongArch")),
        _ => None,
    }
}

fn machine_name(m: u16) -> String {
    match m {
        3 => "x86".into(),
        40 => "ARM".into(),
        62 => "x86-64".into(),
        183 => "AArch64".into(),
        243 => "RISC-V".into(),
        21 => "PowerPC64".into(),
        22 => "s390".into(),
        258 => "LoongArch".into(),
        other => format!("machine code {other}"),
    }
}

/// Header fields read with the file's own word size and byte order.
struct Reader<'a> {
    b: &'a [u8],
    little: bool,
}

impl Reader<'_> {
    fn u16(&self, at: usize) -> u16 {
        let a = [self.b[at], self.b[at + 1]];
        if self.little {
            u16::from_le_bytes(a)
        } else {
            u16::from_be_bytes(a)
        }
    }

    fn u32(&self, at: usize) -> u32 {
        let a: [u8; 4] = self.b[at..at + 4].try_into().unwrap_or_default();
        if self.little {
            u32::from_le_bytes(a)
        } else {
            u32::from_be_bytes(a)
        }
    }

    fn u64(&self, at: usize) -> u64 {
        let a: [u8; 8] = self.b[at..at + 8].try_into().unwrap_or_default();
        if self.little {
            u64::from_le_bytes(a)
        } else {
            u64::from_be_bytes(a)
        }
    }

    /// An address-sized field: 4 bytes in ELF32, 8 in ELF64.
    fn word(&self, at: usize, wide: bool) -> u64 {
        if wide {
            self.u64(at)
        } else {
            u64::from(self.u32(at))
        }
    }
}

fn read_at(f: &mut File, offset: u64, len: usize) -> Result<Vec<u8>, String> {
    let mut buf = vec![0u8; len];
    f.seek(SeekFrom::Start(offset))
        .and_then(|_| f.read_exact(&mut buf))
        .map_err(|e| format!("cannot read {len} bytes at offset {offset}: {e}"))?;
    Ok(buf)
}

/// Refuses `path` unless it is an ELF shared object for this machine whose headers,
/// segments and sections all lie inside the file. The message says what is wrong, in
/// words a user can act on; the caller prefixes the file name.
pub fn check(path: &Path) -> Result<(), String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    let size = meta.len();
    let mut f = File::open(path).map_err(|e| format!("cannot open: {e}"))?;
    if size < 16 {
        return Err(format!(
            "not a shared library: the file has only {size} bytes"
        ));
    }
    let ident = read_at(&mut f, 0, 16)?;
    if ident[..4] != *b"\x7fELF" {
        return Err("not a shared library: it does not start with the ELF magic number (random bytes, a text file, or another format)".into());
    }
    let wide = match ident[4] {
        1 => false,
        2 => true,
        c => return Err(format!("not a valid ELF file: unknown class {c}")),
    };
    let host_wide = cfg!(target_pointer_width = "64");
    if wide != host_wide {
        return Err(format!(
            "an ELF{} library, but this host is {}-bit",
            if wide { "64" } else { "32" },
            if host_wide { 64 } else { 32 }
        ));
    }
    let little = match ident[5] {
        1 => true,
        2 => false,
        d => return Err(format!("not a valid ELF file: unknown byte order {d}")),
    };
    if little != cfg!(target_endian = "little") {
        return Err(format!(
            "a {}-endian library, but this host is {}-endian",
            if little { "little" } else { "big" },
            if little { "big" } else { "little" }
        ));
    }
    let ehsize: usize = if wide { 64 } else { 52 };
    if size < ehsize as u64 {
        return Err(format!(
            "truncated: {size} bytes, shorter than an ELF header ({ehsize} bytes)"
        ));
    }
    let eh = read_at(&mut f, 0, ehsize)?;
    let r = Reader { b: &eh, little };
    let e_type = r.u16(16);
    let machine = r.u16(18);
    if e_type != ET_DYN {
        let what = match e_type {
            1 => "a relocatable object (.o), not a shared library: link it with -shared",
            2 => {
                "an executable, not a shared library: build it with -shared (or crate-type cdylib)"
            }
            4 => "a core dump, not a shared library",
            _ => "an ELF file that is not a shared library",
        };
        return Err(what.into());
    }
    if let Some((want, name)) = host_machine() {
        if machine != want {
            return Err(format!(
                "built for {}, but this host is {name}",
                machine_name(machine)
            ));
        }
    }
    let (phoff, shoff) = if wide {
        (r.u64(32), r.u64(40))
    } else {
        (u64::from(r.u32(28)), u64::from(r.u32(32)))
    };
    let (phentsize, phnum, shentsize, shnum) = if wide {
        (r.u16(54), r.u16(56), r.u16(58), r.u16(60))
    } else {
        (r.u16(42), r.u16(44), r.u16(46), r.u16(48))
    };
    let (want_ph, want_sh) = if wide { (56u16, 64u16) } else { (32, 40) };
    if phnum == 0 {
        return Err("not a loadable library: it has no program headers".into());
    }
    if phentsize != want_ph {
        return Err(format!(
            "not a valid ELF file: program header size {phentsize}, expected {want_ph}"
        ));
    }
    let ph_end = phoff.saturating_add(u64::from(phnum) * u64::from(phentsize));
    if ph_end > size {
        return Err(truncated("its program headers", ph_end, size));
    }
    let ph = read_at(&mut f, phoff, phnum as usize * phentsize as usize)?;
    let r = Reader { b: &ph, little };
    let mut loads = 0;
    for i in 0..(phnum as usize).min(MAX_HEADERS) {
        let at = i * phentsize as usize;
        let p_type = r.u32(at);
        let (offset, filesz) = if wide {
            (r.u64(at + 8), r.u64(at + 32))
        } else {
            (u64::from(r.u32(at + 4)), u64::from(r.u32(at + 16)))
        };
        let end = offset.saturating_add(filesz);
        if p_type == PT_LOAD {
            loads += 1;
        }
        if filesz > 0 && end > size {
            return Err(truncated(&format!("segment {i}"), end, size));
        }
    }
    if loads == 0 {
        return Err("not a loadable library: it has no loadable segment".into());
    }
    // Section headers are optional (a stripped library may have none), but when they are
    // there they must lie in the file too.
    if shnum > 0 {
        if shentsize != want_sh {
            return Err(format!(
                "not a valid ELF file: section header size {shentsize}, expected {want_sh}"
            ));
        }
        let sh_end = shoff.saturating_add(u64::from(shnum) * u64::from(shentsize));
        if sh_end > size {
            return Err(truncated("its section headers", sh_end, size));
        }
        let sh = read_at(&mut f, shoff, shnum as usize * shentsize as usize)?;
        let r = Reader { b: &sh, little };
        for i in 0..shnum as usize {
            let at = i * shentsize as usize;
            let sh_type = r.u32(at + 4);
            let (offset, len) = if wide {
                (r.word(at + 24, true), r.word(at + 32, true))
            } else {
                (r.word(at + 16, false), r.word(at + 20, false))
            };
            let end = offset.saturating_add(len);
            if sh_type != SHT_NOBITS && len > 0 && end > size {
                return Err(truncated(&format!("section {i}"), end, size));
            }
        }
    }
    Ok(())
}

fn truncated(what: &str, end: u64, size: u64) -> String {
    format!("truncated: {what} end at byte {end}, but the file has only {size} bytes (an interrupted copy or build?)")
}
