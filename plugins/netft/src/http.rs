//! Reading calibration factors from the box's web server.
//!
//! The Net F/T publishes its configuration as XML (`/netftapi2.xml`), with
//! the counts-per-force and counts-per-torque of the active calibration in
//! the `cfgcpf` and `cfgcpt` elements. Reading them at start-up avoids a
//! hand-copied factor going stale when someone switches the box to another
//! calibration or unit.
//!
//! The client here is deliberately tiny: one blocking HTTP/1.0 GET over a
//! `TcpStream`, with a connect timeout and an overall deadline, and a
//! minimal extractor that finds the text of the first `<tag>…</tag>`. It
//! handles the one small, flat document this crate needs without pulling an
//! HTTP or XML dependency into a real-time driver. HTTP/1.0 is used so the
//! server answers with a plain body and closes the connection: no chunked
//! encoding or keep-alive to handle.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use crate::error::NetFtError;

/// Largest response accepted; the real document is a few kilobytes.
const MAX_RESPONSE: usize = 256 * 1024;

/// Calibration read from the box.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// `cfgcpf`: counts per unit of force.
    pub counts_per_force: f64,
    /// `cfgcpt`: counts per unit of torque.
    pub counts_per_torque: f64,
    /// `scfgfu`, the box's force unit name, when the document has one.
    /// Reported for logging only; it is not interpreted.
    pub force_units: Option<String>,
    /// `scfgtu`, the box's torque unit name, when the document has one.
    /// Reported for logging only; it is not interpreted.
    pub torque_units: Option<String>,
}

/// Fetches `path` from `address` and reads `cfgcpf` / `cfgcpt`.
pub fn fetch_calibration(
    address: SocketAddr,
    path: &str,
    timeout: Duration,
) -> Result<Calibration, NetFtError> {
    let fail = |reason: String| NetFtError::Calibration {
        address,
        path: path.to_owned(),
        reason,
    };
    let body = http_get(address, path, timeout).map_err(fail)?;
    let text = String::from_utf8_lossy(&body);
    let factor = |tag: &str| -> Result<f64, NetFtError> {
        let raw = extract_tag(&text, tag)
            .ok_or_else(|| fail(format!("no <{tag}> element in the response")))?;
        let value: f64 = raw
            .parse()
            .map_err(|_| fail(format!("<{tag}> is not a number: {raw:?}")))?;
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(fail(format!("<{tag}> must be > 0, got {value}")))
        }
    };
    Ok(Calibration {
        counts_per_force: factor("cfgcpf")?,
        counts_per_torque: factor("cfgcpt")?,
        force_units: extract_tag(&text, "scfgfu").map(str::to_owned),
        torque_units: extract_tag(&text, "scfgtu").map(str::to_owned),
    })
}

/// Blocking HTTP/1.0 GET; returns the body of a 200 response.
///
/// `timeout` bounds the connect, and separately the whole request/response
/// exchange after it.
pub fn http_get(address: SocketAddr, path: &str, timeout: Duration) -> Result<Vec<u8>, String> {
    let mut stream = TcpStream::connect_timeout(&address, timeout)
        .map_err(|e| format!("connect failed within {timeout:?}: {e}"))?;
    let deadline = Instant::now() + timeout;
    let remaining = || {
        deadline
            .checked_duration_since(Instant::now())
            .filter(|d| !d.is_zero())
            .ok_or_else(|| format!("no complete response within {timeout:?}"))
    };
    stream
        .set_write_timeout(Some(remaining()?))
        .map_err(|e| e.to_string())?;
    let request = format!(
        "GET {path} HTTP/1.0\r\nHost: {}\r\nAccept: text/xml\r\nConnection: close\r\n\r\n",
        address.ip()
    );
    stream
        .write_all(request.as_bytes())
        .map_err(|e| format!("sending request failed: {e}"))?;

    let mut response = Vec::new();
    let mut chunk = [0u8; 4096];
    loop {
        stream
            .set_read_timeout(Some(remaining()?))
            .map_err(|e| e.to_string())?;
        match stream.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => {
                response.extend_from_slice(&chunk[..n]);
                if response.len() > MAX_RESPONSE {
                    return Err(format!("response larger than {MAX_RESPONSE} bytes"));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(format!("no complete response within {timeout:?}"))
            }
            Err(e) => return Err(format!("reading response failed: {e}")),
        }
    }
    parse_response(&response)
}

/// Splits a raw HTTP response, checks for status 200, returns the body.
fn parse_response(response: &[u8]) -> Result<Vec<u8>, String> {
    let (head_len, sep_len) = find(response, b"\r\n\r\n")
        .map(|i| (i, 4))
        .or_else(|| find(response, b"\n\n").map(|i| (i, 2)))
        .ok_or("response has no end of headers")?;
    let head = String::from_utf8_lossy(&response[..head_len]);
    let mut lines = head.lines();
    let status_line = lines.next().unwrap_or_default();
    let mut parts = status_line.split_whitespace();
    let (version, code) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    if !version.starts_with("HTTP/") {
        return Err(format!("not an HTTP response: {status_line:?}"));
    }
    if code != "200" {
        return Err(format!("expected status 200, got {status_line:?}"));
    }
    for line in lines {
        if let Some((name, value)) = line.split_once(':') {
            if name.trim().eq_ignore_ascii_case("transfer-encoding")
                && !value.trim().eq_ignore_ascii_case("identity")
            {
                return Err(format!("unsupported transfer encoding {:?}", value.trim()));
            }
        }
    }
    Ok(response[head_len + sep_len..].to_vec())
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

/// Text between the first `<tag>` (attributes allowed) and the following
/// `</tag>`, trimmed. `None` if the element is absent or not closed.
///
/// This is not an XML parser: no entities, CDATA or nesting of the same
/// tag. It is meant for flat documents of simple values like
/// `netftapi2.xml`.
pub fn extract_tag<'a>(xml: &'a str, tag: &str) -> Option<&'a str> {
    let open = format!("<{tag}");
    let close = format!("</{tag}>");
    let mut from = 0;
    while let Some(rel) = xml[from..].find(&open) {
        let after_name = from + rel + open.len();
        let rest = &xml[after_name..];
        match rest.chars().next() {
            // `<tag>` or `<tag attr="...">`
            Some('>') | Some(' ') | Some('\t') | Some('\r') | Some('\n') => {
                let gt = rest.find('>')?;
                if rest[..gt].ends_with('/') {
                    return Some(""); // <tag/>
                }
                let content_start = after_name + gt + 1;
                let end = xml[content_start..].find(&close)?;
                return Some(xml[content_start..content_start + end].trim());
            }
            Some('/') if rest.starts_with("/>") => return Some(""),
            // `<tagother>`: a longer name sharing the prefix; keep looking.
            _ => from = after_name,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;
    use std::thread;

    /// Serves `reply` once on an ephemeral loopback port; returns the port's
    /// address and a handle yielding the request that was received.
    fn serve_once(reply: &'static [u8]) -> (SocketAddr, thread::JoinHandle<String>) {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let handle = thread::spawn(move || {
            let (mut conn, _) = listener.accept().unwrap();
            conn.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
            let mut req = Vec::new();
            let mut buf = [0u8; 1024];
            while find(&req, b"\r\n\r\n").is_none() {
                let n = conn.read(&mut buf).unwrap();
                if n == 0 {
                    break;
                }
                req.extend_from_slice(&buf[..n]);
            }
            conn.write_all(reply).unwrap();
            String::from_utf8(req).unwrap()
        });
        (addr, handle)
    }

    const XML_OK: &[u8] = b"HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\n\r\n\
        <?xml version=\"1.0\"?>\n<netft>\n<cfgcpf>1000000</cfgcpf>\
        <cfgcpt> 1000 </cfgcpt><scfgfu>N</scfgfu><scfgtu>Nm</scfgtu>\n</netft>\n";

    #[test]
    fn fetches_calibration_from_loopback_server() {
        let (addr, server) = serve_once(XML_OK);
        let cal = fetch_calibration(addr, "/netftapi2.xml", Duration::from_secs(2)).unwrap();
        assert_eq!(
            cal,
            Calibration {
                counts_per_force: 1_000_000.0,
                counts_per_torque: 1000.0,
                force_units: Some("N".into()),
                torque_units: Some("Nm".into()),
            }
        );
        let request = server.join().unwrap();
        assert!(
            request.starts_with("GET /netftapi2.xml HTTP/1.0\r\n"),
            "{request}"
        );
        assert!(request.contains("\r\nHost: 127.0.0.1\r\n"), "{request}");
    }

    #[test]
    fn non_200_is_an_error_naming_the_status() {
        let (addr, server) = serve_once(b"HTTP/1.0 404 Not Found\r\n\r\nnope");
        let err = fetch_calibration(addr, "/netftapi2.xml", Duration::from_secs(2)).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("404"), "{msg}");
        assert!(
            msg.contains(&format!("http://{addr}/netftapi2.xml")),
            "{msg}"
        );
        server.join().unwrap();
    }

    #[test]
    fn missing_or_bad_factor_is_an_error() {
        let (addr, server) =
            serve_once(b"HTTP/1.0 200 OK\r\n\r\n<netft><cfgcpf>abc</cfgcpf></netft>");
        let msg = fetch_calibration(addr, "/x", Duration::from_secs(2))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("<cfgcpf> is not a number"), "{msg}");
        server.join().unwrap();

        let (addr, server) =
            serve_once(b"HTTP/1.0 200 OK\r\n\r\n<netft><cfgcpf>5</cfgcpf></netft>");
        let msg = fetch_calibration(addr, "/x", Duration::from_secs(2))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("no <cfgcpt> element"), "{msg}");
        server.join().unwrap();
    }

    #[test]
    fn silent_server_times_out() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        // Accepts (via the backlog) but never answers.
        let started = Instant::now();
        let err = http_get(addr, "/", Duration::from_millis(150)).unwrap_err();
        assert!(err.contains("no complete response"), "{err}");
        assert!(started.elapsed() < Duration::from_secs(2));
        drop(listener);
    }

    #[test]
    fn connection_refused_is_an_error() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        drop(listener);
        let err = http_get(addr, "/", Duration::from_millis(500)).unwrap_err();
        assert!(err.contains("connect failed"), "{err}");
    }

    #[test]
    fn response_parsing() {
        assert_eq!(
            parse_response(b"HTTP/1.1 200 OK\nA: b\n\nbody").unwrap(),
            b"body"
        );
        assert!(parse_response(b"garbage").is_err());
        assert!(parse_response(b"SMTP 200 x\r\n\r\n").is_err());
        assert!(
            parse_response(b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n4\r\nbody")
                .unwrap_err()
                .contains("chunked")
        );
    }

    #[test]
    fn tag_extraction() {
        let xml = "<a><cfgcpfx>9</cfgcpfx><cfgcpf unit=\"x\">\n 42 \n</cfgcpf><e/><f></f></a>";
        assert_eq!(extract_tag(xml, "cfgcpf"), Some("42"));
        assert_eq!(extract_tag(xml, "cfgcpfx"), Some("9"));
        assert_eq!(extract_tag(xml, "e"), Some(""));
        assert_eq!(extract_tag(xml, "f"), Some(""));
        assert_eq!(extract_tag(xml, "missing"), None);
        assert_eq!(extract_tag("<open>never closed", "open"), None);
        assert_eq!(extract_tag("<", "x"), None);
    }
}
