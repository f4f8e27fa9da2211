//! Bad config and bad messages: clear errors naming the key or the problem, never a panic
//! or a silent default.

use tines_ros2::camera::{decode_color, decode_depth};
use tines_ros2::config::{CameraConfig, Check, FtConfig, RobotConfig};
use tines_ros2::msgs::Image;

fn parse<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_saphyr::from_str(s).map_err(|e| e.to_string())
}

#[test]
fn unknown_keys_and_bad_values_are_refused_by_name() {
    let e = parse::<FtConfig>("topic: /ft\nstale_after: 0.1\n").unwrap_err();
    assert!(e.contains("stale_after"), "{e}");
    let e = parse::<FtConfig>("qos: { reliability: sometimes, depth: 5 }\n").unwrap_err();
    assert!(e.contains("sometimes"), "{e}");

    let check = |yaml: &str| {
        parse::<FtConfig>(yaml)
            .unwrap()
            .check()
            .unwrap_err()
            .to_string()
    };
    assert!(check("link: { domain_id: 233 }\n").contains("domain_id"));
    assert!(check("stale_after_s: -1\n").contains("stale_after_s"));
    assert!(check("stale_after_s: .nan\n").contains("stale_after_s"));
    assert!(check("queue: 0\n").contains("queue"));
    assert!(check("qos: { reliability: best_effort, depth: 0 }\n").contains("qos.depth"));
    assert!(check("tare: { local: { samples: 0 } }\n").contains("tare.local.samples"));
    assert!(check("link: { node: \"bad name!\" }\n").contains("node"));
    assert!(
        parse::<FtConfig>("{}").unwrap().check().is_ok(),
        "defaults are valid"
    );
}

#[test]
fn a_camera_needs_exactly_one_extrinsics_and_a_unit_quaternion() {
    let base = "color_topic: /c\ninfo_topic: /i\n";
    let check = |extra: &str| {
        parse::<CameraConfig>(&format!("{base}{extra}"))
            .unwrap()
            .check()
            .map_err(|e| e.to_string())
    };
    assert!(check("").unwrap_err().contains("exactly one"));
    let fixed = "camera_to_robot: { translation: [0, 0, 0], rotation: [0, 0, 0, 1] }\n";
    let mount = "mount: { tool_to_camera: { translation: [0, 0, 0], rotation: [0, 0, 0, 1] } }\n";
    assert!(check(fixed).is_ok());
    assert!(check(mount).is_ok());
    assert!(check(&format!("{fixed}{mount}"))
        .unwrap_err()
        .contains("exactly one"));
    let e =
        check("camera_to_robot: { translation: [0, 0, 0], rotation: [0, 0, 0, 2] }\n").unwrap_err();
    assert!(
        e.contains("camera_to_robot.rotation") && e.contains("unit quaternion"),
        "{e}"
    );
}

#[test]
fn robot_limits_are_checked() {
    let robot = |speed: &str, ws_max: &str, extra: &str| {
        parse::<RobotConfig>(&format!(
            "workspace_min: [0, 0, 0]\nworkspace_max: {ws_max}\nmax_speed: {speed}\nmax_angular_speed: 1\n{extra}"
        ))
        .unwrap()
        .check()
        .map_err(|e| e.to_string())
    };
    assert!(robot("0.5", "[1, 1, 1]", "").is_ok());
    assert!(robot("50", "[1, 1, 1]", "")
        .unwrap_err()
        .contains("max_speed"));
    assert!(robot("0.5", "[-1, 1, 1]", "")
        .unwrap_err()
        .contains("workspace_max"));
    assert!(robot("0.5", "[1, 1, 1]", "control_period_s: 0\n")
        .unwrap_err()
        .contains("control_period_s"));
    assert!(
        parse::<RobotConfig>("max_speed: 0.5\n").is_err(),
        "the workspace is required"
    );
}

fn image(encoding: &str, w: u32, h: u32, step: u32, len: usize) -> Image {
    Image {
        height: h,
        width: w,
        encoding: encoding.into(),
        step,
        data: vec![7u8; len].into(),
        ..Image::default()
    }
}

#[test]
fn images_of_the_wrong_size_or_encoding_are_errors() {
    assert_eq!(decode_color(&image("rgb8", 2, 2, 6, 12)).unwrap().len(), 12);
    // Row padding is skipped.
    let padded = decode_color(&image("bgr8", 2, 2, 8, 16)).unwrap();
    assert_eq!(padded.len(), 12);
    let e = decode_color(&image("rgb8", 2, 2, 6, 11)).unwrap_err();
    assert!(e.contains("11 bytes"), "{e}");
    let e = decode_color(&image("rgb8", 2, 2, 4, 12)).unwrap_err();
    assert!(e.contains("step"), "{e}");
    let e = decode_color(&image("yuv422", 2, 2, 4, 8)).unwrap_err();
    assert!(e.contains("yuv422") && e.contains("rgb8"), "{e}");
    let e = decode_color(&image("rgb8", 0, 0, 0, 0)).unwrap_err();
    assert!(e.contains("empty"), "{e}");

    // 16UC1 is millimetres, little- or big-endian.
    let mut d = image("16UC1", 1, 1, 2, 2);
    d.data = vec![0xe8, 0x03].into();
    assert_eq!(decode_depth(&d).unwrap(), vec![1.0]);
    d.is_bigendian = 1;
    d.data = vec![0x03, 0xe8].into();
    assert_eq!(decode_depth(&d).unwrap(), vec![1.0]);
    let mut f = image("32FC1", 1, 1, 4, 4);
    f.data = 0.75f32.to_le_bytes().to_vec().into();
    assert_eq!(decode_depth(&f).unwrap(), vec![0.75]);
    let e = decode_depth(&image("32FC1", 2, 2, 8, 15)).unwrap_err();
    assert!(e.contains("15 bytes"), "{e}");
    let e = decode_depth(&image("8UC1", 1, 1, 1, 1)).unwrap_err();
    assert!(e.contains("16UC1") && e.contains("32FC1"), "{e}");
}
