//! `tines view`: the run record drawn in a browser, live from a running process or
//! replayed from a file. Hand-written HTTP/1.1 on `std::net`, one thread per
//! connection, Server-Sent Events for the stream, and one page with no external assets
//! (it works offline on a robot PC).
//!
//! The tick never waits for a browser: the recorder hands each tick's chunk to a
//! bounded channel with `try_send` (a full channel loses the chunk, counted); a pump
//! thread appends it to the history; each browser's thread follows the history at its
//! own pace, and one that falls more than [`MAX_LAG`] chunks behind skips to the end,
//! counts the frames it lost and tells its page, which reloads the history up to there.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender};

/// The page, served at `/`.
pub const PAGE: &str = include_str!("page.html");

/// How far (in chunks) a browser may fall behind before it skips ahead.
pub const MAX_LAG: usize = 4096;

/// Chunks a live run may queue for the pump before the recorder drops them.
pub const CHANNEL: usize = 4096;

/// What every connection reads: the record so far, in chunks of whole lines.
#[derive(Default)]
pub struct History {
    chunks: Mutex<Vec<Arc<str>>>,
    grew: Condvar,
    done: AtomicBool,
    /// Chunks browsers skipped because they were too slow.
    pub lost_frames: AtomicU64,
    /// Chunks the recorder could not hand over (channel full); set by the caller.
    pub dropped: AtomicU64,
}

impl History {
    fn push(&self, c: Arc<str>) {
        self.chunks
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(c);
        self.grew.notify_all();
    }

    fn finish(&self) {
        self.done.store(true, Ordering::SeqCst);
        let _g = self.chunks.lock();
        self.grew.notify_all();
    }

    fn len(&self) -> usize {
        self.chunks.lock().unwrap_or_else(|e| e.into_inner()).len()
    }
}

/// A view being served.
pub struct View {
    pub addr: SocketAddr,
    pub history: Arc<History>,
}

fn bind(addr: &str) -> Result<TcpListener, String> {
    TcpListener::bind(addr).map_err(|e| format!("--view {addr}: cannot listen there: {e}"))
}

fn accept_loop(listener: TcpListener, history: Arc<History>) {
    for conn in listener.incoming() {
        let Ok(conn) = conn else { continue };
        let h = history.clone();
        let _ = std::thread::Builder::new()
            .name("tines-view-conn".into())
            .spawn(move || {
                let _ = handle(conn, &h);
            });
    }
}

/// Serves a live run: returns the view and the sender the recorder writes chunks to
/// (attach it with [`crate::Recorder::attach_view`]); `head` is the record's start.
pub fn serve_live(addr: &str, head: Arc<str>) -> Result<(View, Sender<Arc<str>>), String> {
    let listener = bind(addr)?;
    let local = listener.local_addr().map_err(|e| e.to_string())?;
    let history = Arc::new(History::default());
    history.push(head);
    let (tx, rx): (Sender<Arc<str>>, Receiver<Arc<str>>) = crossbeam_channel::bounded(CHANNEL);
    let h = history.clone();
    std::thread::Builder::new()
        .name("tines-view-pump".into())
        .spawn(move || {
            for c in rx {
                h.push(c);
            }
            h.finish();
        })
        .map_err(|e| e.to_string())?;
    let h = history.clone();
    std::thread::Builder::new()
        .name("tines-view".into())
        .spawn(move || accept_loop(listener, h))
        .map_err(|e| e.to_string())?;
    Ok((
        View {
            addr: local,
            history,
        },
        tx,
    ))
}

/// Serves a recorded file's text (already read) until the process ends.
pub fn serve_file(addr: &str, text: String) -> Result<View, String> {
    let listener = bind(addr)?;
    let local = listener.local_addr().map_err(|e| e.to_string())?;
    let history = Arc::new(History::default());
    history.push(Arc::from(text.as_str()));
    history.finish();
    let h = history.clone();
    std::thread::Builder::new()
        .name("tines-view".into())
        .spawn(move || accept_loop(listener, h))
        .map_err(|e| e.to_string())?;
    Ok(View {
        addr: local,
        history,
    })
}

fn respond(conn: &mut TcpStream, status: &str, ty: &str, body: &[u8]) -> std::io::Result<()> {
    write!(
        conn,
        "HTTP/1.1 {status}\r\nContent-Type: {ty}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    conn.write_all(body)?;
    conn.flush()
}

fn query(target: &str, key: &str) -> Option<usize> {
    let (_, q) = target.split_once('?')?;
    q.split('&')
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
        .and_then(|v| v.parse().ok())
}

fn handle(mut conn: TcpStream, h: &History) -> std::io::Result<()> {
    conn.set_read_timeout(Some(Duration::from_secs(10)))?;
    // A browser that stops reading is given up on after this, never waited for.
    conn.set_write_timeout(Some(Duration::from_secs(5)))?;
    let mut reader = BufReader::new(conn.try_clone()?);
    let mut request = String::new();
    reader.read_line(&mut request)?;
    // Headers are read and ignored (bounded, so a bad client cannot hold us).
    for _ in 0..100 {
        let mut l = String::new();
        if reader.read_line(&mut l)? == 0 || l == "\r\n" || l == "\n" {
            break;
        }
    }
    let mut parts = request.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or("/"));
    if method != "GET" {
        return respond(
            &mut conn,
            "405 Method Not Allowed",
            "text/plain",
            b"GET only\n",
        );
    }
    let path = target.split('?').next().unwrap_or("/");
    match path {
        "/" | "/index.html" => respond(
            &mut conn,
            "200 OK",
            "text/html; charset=utf-8",
            PAGE.as_bytes(),
        ),
        "/record" => {
            let chunks = h.chunks.lock().unwrap_or_else(|e| e.into_inner()).clone();
            let upto = query(target, "upto")
                .unwrap_or(chunks.len())
                .min(chunks.len());
            let body: String = chunks[..upto].iter().map(|c| &**c).collect();
            respond(&mut conn, "200 OK", "application/x-ndjson", body.as_bytes())
        }
        "/status" => {
            let body = serde_json::json!({
                "chunks": h.len(),
                "done": h.done.load(Ordering::SeqCst),
                "lost_frames": h.lost_frames.load(Ordering::Relaxed),
                "dropped": h.dropped.load(Ordering::Relaxed),
            })
            .to_string();
            respond(&mut conn, "200 OK", "application/json", body.as_bytes())
        }
        "/events" => events(conn, h, query(target, "from").unwrap_or(0)),
        _ => respond(&mut conn, "404 Not Found", "text/plain", b"not found\n"),
    }
}

/// The SSE stream: each chunk as one message (`id` = its index, one `data:` line per
/// record line); `lost` when this browser fell behind; `done` when the run ended.
fn events(mut conn: TcpStream, h: &History, from: usize) -> std::io::Result<()> {
    conn.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
    )?;
    let mut cursor = from;
    let mut out = String::new();
    // What was there when the page connected is sent whole, however long: the lag that
    // counts is what piles up while this page is being served.
    let mut first = true;
    loop {
        let (batch, done, skipped) = {
            let mut g = h.chunks.lock().unwrap_or_else(|e| e.into_inner());
            while g.len() <= cursor && !h.done.load(Ordering::SeqCst) {
                let (ng, timeout) = h
                    .grew
                    .wait_timeout(g, Duration::from_secs(15))
                    .unwrap_or_else(|e| e.into_inner());
                g = ng;
                if timeout.timed_out() && g.len() <= cursor {
                    break;
                }
            }
            let len = g.len();
            let skipped = if !first && len.saturating_sub(cursor) > MAX_LAG {
                let n = len - cursor;
                cursor = len;
                Some(n)
            } else {
                None
            };
            let batch: Vec<Arc<str>> = g[cursor.min(len)..].to_vec();
            first = false;
            (batch, h.done.load(Ordering::SeqCst), skipped)
        };
        out.clear();
        if let Some(n) = skipped {
            h.lost_frames.fetch_add(n as u64, Ordering::Relaxed);
            out.push_str(&format!(
                "event: lost\ndata: {{\"lost\":{n},\"upto\":{cursor}}}\n\n"
            ));
        }
        if batch.is_empty() && !done && skipped.is_none() {
            // Keeps the connection alive through a quiet run.
            out.push_str(": idle\n\n");
        }
        for c in &batch {
            out.push_str(&format!("id: {}\n", cursor + 1));
            for line in c.lines() {
                out.push_str("data: ");
                out.push_str(line);
                out.push('\n');
            }
            out.push('\n');
            cursor += 1;
        }
        if done && h.len() <= cursor {
            out.push_str("event: done\ndata: {}\n\n");
            conn.write_all(out.as_bytes())?;
            return conn.flush();
        }
        conn.write_all(out.as_bytes())?;
        conn.flush()?;
    }
}
