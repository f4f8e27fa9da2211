//! The view's back-pressure: a browser that stops reading never slows the sender (the
//! tick), falls behind, skips ahead and is told how many frames it lost; the history a
//! page reloads from stays whole.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::Arc;
use std::time::{Duration, Instant};

use tines_record::view;

fn get(addr: std::net::SocketAddr, path: &str) -> String {
    let mut c = TcpStream::connect(addr).unwrap();
    write!(c, "GET {path} HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let mut s = String::new();
    c.read_to_string(&mut s).unwrap();
    s
}

#[test]
fn a_stalled_browser_loses_counted_frames_and_never_blocks_the_sender() {
    let (v, tx) = view::serve_live("127.0.0.1:0", Arc::from("{\"k\":\"head\"}\n")).unwrap();
    // A browser that asks for the stream, then reads nothing for a while.
    let mut slow = TcpStream::connect(v.addr).unwrap();
    write!(slow, "GET /events?from=0 HTTP/1.1\r\nHost: x\r\n\r\n").unwrap();
    let line = format!("{{\"k\":\"tick\",\"pad\":\"{}\"}}\n", "x".repeat(1000));
    let chunk: Arc<str> = Arc::from(line.as_str());
    let n = 3 * view::MAX_LAG + 5000;
    let mut worst = Duration::ZERO;
    let mut dropped = 0;
    for _ in 0..n {
        let t = Instant::now();
        if tx.try_send(chunk.clone()).is_err() {
            dropped += 1; // the recorder counts these as `view_lost`
        }
        worst = worst.max(t.elapsed());
        // The pump drains the channel; a tick period is far longer than this.
        std::thread::sleep(Duration::from_micros(20));
    }
    assert!(worst < Duration::from_millis(5), "a send took {worst:?}");
    std::thread::sleep(Duration::from_millis(300));
    drop(tx); // the run ends
              // Now the browser reads: it was skipped ahead, and told.
    slow.set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut got = String::new();
    let _ = slow.read_to_string(&mut got);
    assert!(
        got.contains("event: lost\ndata: {\"lost\":"),
        "no lost event"
    );
    assert!(
        got.ends_with("event: done\ndata: {}\n\n"),
        "stream did not end"
    );
    let lost = v
        .history
        .lost_frames
        .load(std::sync::atomic::Ordering::Relaxed);
    assert!(lost > 0);
    let frames = got.matches("data: {\"k\":\"tick\"").count();
    assert!(frames < n, "the slow browser got every frame");
    // The history (what the page reloads) kept every chunk the channel took.
    let record = get(v.addr, "/record");
    let body = record.split("\r\n\r\n").nth(1).unwrap();
    assert_eq!(body.lines().count(), 1 + n - dropped);
    let status = get(v.addr, "/status");
    assert!(
        status.contains(&format!("\"lost_frames\":{lost}")),
        "{status}"
    );
    // A page that keeps up loses nothing.
    let fresh = get(v.addr, "/events?from=0");
    assert!(!fresh.contains("event: lost"));
    assert_eq!(fresh.matches("data: {\"k\":\"tick\"").count(), n - dropped);
}

#[test]
fn the_page_has_no_external_assets() {
    let (v, _tx) = view::serve_live("127.0.0.1:0", Arc::from("")).unwrap();
    let page = get(v.addr, "/");
    assert!(page.starts_with("HTTP/1.1 200 OK"));
    for bad in ["src=\"http", "href=\"http", "@import", "url(http"] {
        assert!(!page.contains(bad), "{bad}");
    }
    assert!(get(v.addr, "/nope").starts_with("HTTP/1.1 404"));
}
