//! An RGB-D camera from `sensor_msgs/Image` (colour, depth) and `sensor_msgs/CameraInfo`.
//!
//! Colour and depth arrive on separate topics; a frame is a colour image and the depth
//! image whose header stamps are closest, within `pair_tolerance_s` (the "exact time"
//! pairing of message_filters when the driver stamps both from one exposure, as
//! realsense2_camera does). Intrinsics are the colour CameraInfo's K, and its size must
//! match the image. Decoding (rgb8/bgr8, 16UC1 mm / 32FC1 m, byte order, row padding)
//! happens at capture, not on the receive thread, so a 30 Hz stream costs a copy only.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use crate::config::{CameraConfig, Check};
use crate::link::{Link, Reader};
use crate::msgs::{CameraInfo, Image, Time};
use crate::Ros2Error;

/// Pinhole intrinsics, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

/// A decoded colour + depth pair.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFrame {
    /// The colour image's header stamp.
    pub stamp: Time,
    /// When the later of the two images arrived here.
    pub received: Instant,
    pub width: usize,
    pub height: usize,
    /// RGB, row-major, 3 bytes a pixel.
    pub rgb: Vec<u8>,
    /// Metres along the optical axis (0 or NaN where the sensor has none); empty when no
    /// depth topic is configured.
    pub depth: Vec<f32>,
    pub intrinsics: Intrinsics,
    /// The camera's optical frame (x right, y down, z forward) in the robot frame: fixed,
    /// or the arm's pose at the image's stamp times the mount.
    pub camera_to_robot: nalgebra::Isometry3<f64>,
}

/// Counters since start.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CameraStats {
    pub color_received: u64,
    pub depth_received: u64,
    pub info_received: u64,
    /// Frames handed out.
    pub captured: u64,
}

const KEEP: usize = 8;

#[derive(Default)]
struct State {
    color: VecDeque<(Image, Instant)>,
    depth: VecDeque<(Image, Instant)>,
    info: Option<CameraInfo>,
    /// The arm's recent poses (stamp ns, pose), for a camera on the arm.
    arm: VecDeque<(i64, nalgebra::Isometry3<f64>)>,
    stats: CameraStats,
}

struct Shared {
    state: Mutex<State>,
    arrived: Condvar,
}

pub struct CameraDriver {
    cfg: CameraConfig,
    shared: Arc<Shared>,
    _readers: Vec<Reader>,
    _link: Arc<Link>,
}

impl CameraDriver {
    pub fn start(cfg: CameraConfig) -> Result<CameraDriver, Ros2Error> {
        cfg.check()?;
        let link = Link::open(&cfg.link)?;
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            arrived: Condvar::new(),
        });
        let mut readers = Vec::new();
        let image = ("sensor_msgs", "Image");
        let sub = link.subscribe::<Image>(&cfg.color_topic, image, &cfg.qos)?;
        let s = shared.clone();
        readers.push(Reader::spawn(&cfg.color_topic, sub, move |m, _, at| {
            s.push(|st| {
                st.stats.color_received += 1;
                push_bounded(&mut st.color, (m, at));
            })
        })?);
        if let Some(topic) = &cfg.depth_topic {
            let sub = link.subscribe::<Image>(topic, image, &cfg.qos)?;
            let s = shared.clone();
            readers.push(Reader::spawn(topic, sub, move |m, _, at| {
                s.push(|st| {
                    st.stats.depth_received += 1;
                    push_bounded(&mut st.depth, (m, at));
                })
            })?);
        }
        // CameraInfo is often latched (transient local) and slow: reliable, keep the last.
        let sub =
            link.subscribe::<CameraInfo>(&cfg.info_topic, ("sensor_msgs", "CameraInfo"), &cfg.qos)?;
        if let Some(mount) = &cfg.mount {
            let sub = link.subscribe::<crate::msgs::PoseStamped>(
                &mount.pose_topic,
                ("geometry_msgs", "PoseStamped"),
                &mount.pose_qos,
            )?;
            let s = shared.clone();
            readers.push(Reader::spawn(&mount.pose_topic, sub, move |m, _, _| {
                let p = m.pose;
                let q = p.orientation;
                let iso = nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::new(p.position.x, p.position.y, p.position.z),
                    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        q.w, q.x, q.y, q.z,
                    )),
                );
                let mut st = s.lock();
                if st.arm.len() >= 512 {
                    st.arm.pop_front();
                }
                st.arm.push_back((m.header.stamp.as_nanos(), iso));
            })?);
        }
        let s = shared.clone();
        readers.push(Reader::spawn(&cfg.info_topic, sub, move |m, _, _| {
            s.push(|st| {
                st.stats.info_received += 1;
                st.info = Some(m);
            })
        })?);
        Ok(CameraDriver {
            cfg,
            shared,
            _readers: readers,
            _link: link,
        })
    }

    pub fn config(&self) -> &CameraConfig {
        &self.cfg
    }

    pub fn stats(&self) -> CameraStats {
        self.shared.lock().stats
    }

    /// The newest colour + depth pair no older than `stale_after_s`, waiting up to
    /// `capture_timeout_s` for one.
    pub fn capture(&self) -> Result<CameraFrame, Ros2Error> {
        let timeout = Duration::from_secs_f64(self.cfg.capture_timeout_s);
        let deadline = Instant::now() + timeout;
        let mut st = self.shared.lock();
        loop {
            if let Some(frame) = self.try_pair(&st)? {
                st.stats.captured += 1;
                return Ok(frame);
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(self.why_none(&st));
            }
            st = self
                .shared
                .arrived
                .wait_timeout(st, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }

    fn why_none(&self, st: &State) -> Ros2Error {
        let waited_s = self.cfg.capture_timeout_s;
        let topic = if st.color.is_empty() {
            self.cfg.color_topic.clone()
        } else if st.info.is_none() {
            self.cfg.info_topic.clone()
        } else if let (Some(d), true) = (&self.cfg.depth_topic, st.depth.is_empty()) {
            d.clone()
        } else {
            return Ros2Error::BadMessage {
                topic: self.cfg.color_topic.clone(),
                reason: format!(
                    "no fresh colour and depth pair with stamps within {} ms (stale after {} ms)",
                    self.cfg.pair_tolerance_s * 1e3,
                    self.cfg.stale_after_s * 1e3
                ),
            };
        };
        Ros2Error::NoData { topic, waited_s }
    }

    fn try_pair(&self, st: &State) -> Result<Option<CameraFrame>, Ros2Error> {
        let Some(info) = &st.info else {
            return Ok(None);
        };
        let stale = Duration::from_secs_f64(self.cfg.stale_after_s);
        let tol = (self.cfg.pair_tolerance_s * 1e9) as i64;
        for (color, c_at) in st.color.iter().rev() {
            if c_at.elapsed() > stale {
                break;
            }
            let depth = if self.cfg.depth_topic.is_some() {
                let t = color.header.stamp.as_nanos();
                let best = st
                    .depth
                    .iter()
                    .filter(|(_, at)| at.elapsed() <= stale)
                    .min_by_key(|(d, _)| (d.header.stamp.as_nanos() - t).abs());
                match best {
                    Some((d, at)) if (d.header.stamp.as_nanos() - t).abs() <= tol => Some((d, *at)),
                    _ => continue,
                }
            } else {
                None
            };
            let camera_to_robot = match (&self.cfg.camera_to_robot, &self.cfg.mount) {
                (Some(e), _) => e.isometry(),
                (None, Some(m)) => {
                    // The arm's pose nearest the exposure; none near enough: no frame yet.
                    let t = color.header.stamp.as_nanos();
                    let near = st.arm.iter().min_by_key(|(s, _)| (s - t).abs());
                    match near {
                        Some((s, pose)) if (s - t).abs() <= 50_000_000 => {
                            pose * m.tool_to_camera.isometry()
                        }
                        _ => continue,
                    }
                }
                (None, None) => nalgebra::Isometry3::identity(),
            };
            return self
                .decode(color, *c_at, depth, info, camera_to_robot)
                .map(Some);
        }
        Ok(None)
    }

    fn decode(
        &self,
        color: &Image,
        c_at: Instant,
        depth: Option<(&Image, Instant)>,
        info: &CameraInfo,
        camera_to_robot: nalgebra::Isometry3<f64>,
    ) -> Result<CameraFrame, Ros2Error> {
        let rgb = decode_color(color).map_err(|reason| Ros2Error::BadMessage {
            topic: self.cfg.color_topic.clone(),
            reason,
        })?;
        let (w, h) = (color.width as usize, color.height as usize);
        if (info.width, info.height) != (color.width, color.height) {
            return Err(Ros2Error::BadMessage {
                topic: self.cfg.info_topic.clone(),
                reason: format!(
                    "CameraInfo is {}x{} but the colour image is {w}x{h}",
                    info.width, info.height
                ),
            });
        }
        let k = info.k;
        if !(k[0] > 0.0 && k[4] > 0.0) {
            return Err(Ros2Error::BadMessage {
                topic: self.cfg.info_topic.clone(),
                reason: format!("K has no focal length (fx {}, fy {})", k[0], k[4]),
            });
        }
        let mut received = c_at;
        let depth_m = match depth {
            Some((d, at)) => {
                let topic = self.cfg.depth_topic.clone().unwrap_or_default();
                if (d.width, d.height) != (color.width, color.height) {
                    return Err(Ros2Error::BadMessage {
                        topic,
                        reason: format!(
                            "depth is {}x{} but colour is {w}x{h}: depth must be registered to colour",
                            d.width, d.height
                        ),
                    });
                }
                received = received.max(at);
                decode_depth(d).map_err(|reason| Ros2Error::BadMessage { topic, reason })?
            }
            None => Vec::new(),
        };
        Ok(CameraFrame {
            stamp: color.header.stamp,
            received,
            width: w,
            height: h,
            rgb,
            depth: depth_m,
            intrinsics: Intrinsics {
                fx: k[0],
                fy: k[4],
                cx: k[2],
                cy: k[5],
                width: info.width,
                height: info.height,
            },
            camera_to_robot,
        })
    }
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn push(&self, f: impl FnOnce(&mut State)) {
        f(&mut self.lock());
        self.arrived.notify_all();
    }
}

fn push_bounded<T>(q: &mut VecDeque<T>, v: T) {
    if q.len() >= KEEP {
        q.pop_front();
    }
    q.push_back(v);
}

fn check_size(img: &Image, bytes_per_pixel: usize) -> Result<(), String> {
    let row = img.width as usize * bytes_per_pixel;
    let step = img.step as usize;
    if img.width == 0 || img.height == 0 {
        return Err("empty image".into());
    }
    if step < row {
        return Err(format!("step {step} is shorter than a row of {row} bytes"));
    }
    let need = step * (img.height as usize - 1) + row;
    if img.data.len() < need {
        return Err(format!(
            "{} bytes of data for {}x{} {} with step {step} (need {need})",
            img.data.len(),
            img.width,
            img.height,
            img.encoding
        ));
    }
    Ok(())
}

/// rgb8 or bgr8 (also rgba8/bgra8, alpha dropped) to packed RGB.
pub fn decode_color(img: &Image) -> Result<Vec<u8>, String> {
    let (bpp, order): (usize, [usize; 3]) = match img.encoding.as_str() {
        "rgb8" => (3, [0, 1, 2]),
        "bgr8" => (3, [2, 1, 0]),
        "rgba8" => (4, [0, 1, 2]),
        "bgra8" => (4, [2, 1, 0]),
        other => {
            return Err(format!(
                "colour encoding `{other}` is not supported (rgb8, bgr8, rgba8, bgra8)"
            ))
        }
    };
    check_size(img, bpp)?;
    let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
    let mut out = Vec::with_capacity(w * h * 3);
    for row in img.data.chunks(step).take(h) {
        for px in row[..w * bpp].chunks_exact(bpp) {
            out.extend_from_slice(&[px[order[0]], px[order[1]], px[order[2]]]);
        }
    }
    Ok(out)
}

/// 16UC1 (millimetres, 0 = no reading) or 32FC1 (metres) to metres; 0 stays 0.
pub fn decode_depth(img: &Image) -> Result<Vec<f32>, String> {
    let big = img.is_bigendian != 0;
    let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
    let mut out = Vec::with_capacity(w * h);
    match img.encoding.as_str() {
        "16UC1" | "mono16" => {
            check_size(img, 2)?;
            for row in img.data.chunks(step).take(h) {
                for b in row[..w * 2].chunks_exact(2) {
                    let mm = if big {
                        u16::from_be_bytes([b[0], b[1]])
                    } else {
                        u16::from_le_bytes([b[0], b[1]])
                    };
                    out.push(mm as f32 * 1e-3);
                }
            }
        }
        "32FC1" => {
            check_size(img, 4)?;
            for row in img.data.chunks(step).take(h) {
                for b in row[..w * 4].chunks_exact(4) {
                    let a = [b[0], b[1], b[2], b[3]];
                    out.push(if big {
                        f32::from_be_bytes(a)
                    } else {
                        f32::from_le_bytes(a)
                    });
                }
            }
        }
        other => {
            return Err(format!(
                "depth encoding `{other}` is not supported (16UC1 in mm, 32FC1 in m)"
            ))
        }
    }
    Ok(out)
}
