//! What `camera list` says of a device: its name, driver, formats, sizes and frame rates.

use std::fmt;
use std::path::PathBuf;

use serde::Serialize;
use serde::ser::SerializeStruct;

/// A V4L2 capture device and what it offers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraInfo {
    /// Its device file, e.g. `/dev/video0`.
    pub path: PathBuf,
    /// The device's name (`card`), e.g. the webcam's model.
    pub name: String,
    /// Its driver, e.g. `uvcvideo`.
    pub driver: String,
    /// Its pixel formats.
    pub formats: Vec<FormatInfo>,
}

/// One pixel format of a device.
#[derive(Debug, Clone, PartialEq)]
pub struct FormatInfo {
    /// Its fourcc, e.g. `YUYV`.
    pub fourcc: String,
    /// Whether this crate decodes it.
    pub readable: bool,
    /// Its frame sizes and, for each, the frame rates (frames a second); a device that takes
    /// any size in a range says so in `range` instead.
    pub sizes: Vec<(u32, u32, Vec<f64>)>,
    /// A range of sizes, as the device describes it (`640x480-1920x1080 (step 8x8)`).
    pub range: Option<String>,
}

/// Each size as `{ "width", "height", "fps" }`.
impl Serialize for FormatInfo {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Size<'a> {
            width: u32,
            height: u32,
            fps: &'a [f64],
        }
        let sizes: Vec<Size> = self
            .sizes
            .iter()
            .map(|(width, height, fps)| Size {
                width: *width,
                height: *height,
                fps,
            })
            .collect();
        let mut out = s.serialize_struct("FormatInfo", 4)?;
        out.serialize_field("fourcc", &self.fourcc)?;
        out.serialize_field("readable", &self.readable)?;
        out.serialize_field("sizes", &sizes)?;
        out.serialize_field("range", &self.range)?;
        out.end()
    }
}

impl fmt::Display for CameraInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{} — {} ({})", self.path.display(), self.name, self.driver)?;
        for format in &self.formats {
            let readable = if format.readable {
                ""
            } else {
                " (not read by this tool)"
            };
            let sizes = match &format.range {
                Some(range) => range.clone(),
                None => format
                    .sizes
                    .iter()
                    .map(|(w, h, fps)| {
                        let rates: Vec<String> = fps.iter().map(|r| format!("{r:.0}")).collect();
                        format!("{w}×{h} @ {} fps", rates.join("/"))
                    })
                    .collect::<Vec<_>>()
                    .join(", "),
            };
            writeln!(f, "  {}{readable}: {sizes}", format.fourcc)?;
        }
        Ok(())
    }
}

/// What `camera list` finds: every capture device, or why one could not be read.
#[derive(Debug)]
pub struct CameraList(pub Vec<Result<CameraInfo, crate::WebcamError>>);

/// `{"cameras": [...]}`, an unreadable device as `{"error": "..."}`.
impl Serialize for CameraList {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        #[serde(untagged)]
        enum Entry<'a> {
            Camera(&'a CameraInfo),
            Unreadable { error: String },
        }
        let cameras: Vec<Entry> = self
            .0
            .iter()
            .map(|c| match c {
                Ok(info) => Entry::Camera(info),
                Err(e) => Entry::Unreadable { error: e.to_string() },
            })
            .collect();
        let mut out = s.serialize_struct("CameraList", 1)?;
        out.serialize_field("cameras", &cameras)?;
        out.end()
    }
}

impl fmt::Display for CameraList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return writeln!(f, "no V4L2 capture devices (/dev/video*) on this machine");
        }
        self.0.iter().try_for_each(|c| match c {
            Ok(info) => write!(f, "{info}"),
            Err(e) => writeln!(f, "{e}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_is_listed_with_each_size_and_rate() {
        let info = CameraInfo {
            path: "/dev/video0".into(),
            name: "USB Camera".into(),
            driver: "uvcvideo".into(),
            formats: vec![FormatInfo {
                fourcc: "MJPG".into(),
                readable: true,
                sizes: vec![(800, 600, vec![30.0, 15.0]), (1920, 1080, vec![30.0])],
                range: None,
            }],
        };
        assert_eq!(
            info.to_string(),
            "/dev/video0 — USB Camera (uvcvideo)\n  MJPG: 800×600 @ 30/15 fps, 1920×1080 @ 30 fps\n"
        );
        let json = serde_json::to_value(&info).unwrap();
        assert_eq!(json["formats"][0]["sizes"][1]["width"], 1920);
        assert_eq!(json["formats"][0]["sizes"][0]["fps"][1], 15.0);
    }

    #[test]
    fn a_list_says_when_there_is_nothing_and_which_device_it_could_not_read() {
        assert!(
            CameraList(Vec::new())
                .to_string()
                .starts_with("no V4L2 capture devices")
        );
        let busy = crate::WebcamError::Timeout(std::time::Duration::from_secs(2));
        let list = CameraList(vec![Err(busy)]);
        let json = serde_json::to_value(&list).unwrap();
        assert!(
            json["cameras"][0]["error"].as_str().unwrap().contains("2"),
            "{json}"
        );
    }
}
