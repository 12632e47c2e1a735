//! Webcam pixel formats to RGB.

use image::RgbImage;

use crate::WebcamError;

/// A pixel format this crate decodes, in order of preference: uncompressed first (no JPEG
/// artefacts in the colours the detector thresholds), then compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PixelLayout {
    /// Packed 4:2:2, Y0 U Y1 V per two pixels (BT.601, limited range: what UVC cameras send).
    Yuyv,
    /// Packed 8-bit RGB.
    Rgb24,
    /// Packed 8-bit BGR.
    Bgr24,
    /// A JPEG per frame (fourcc MJPG or JPEG).
    Jpeg,
}

impl PixelLayout {
    const PREFERENCE: [(PixelLayout, &'static [[u8; 4]]); 4] = [
        (PixelLayout::Yuyv, &[*b"YUYV"]),
        (PixelLayout::Rgb24, &[*b"RGB3"]),
        (PixelLayout::Bgr24, &[*b"BGR3"]),
        (PixelLayout::Jpeg, &[*b"MJPG", *b"JPEG"]),
    ];

    /// The layout of a fourcc, if this crate reads it.
    pub fn from_fourcc(fourcc: [u8; 4]) -> Option<PixelLayout> {
        Self::PREFERENCE
            .iter()
            .find(|(_, codes)| codes.contains(&fourcc))
            .map(|(l, _)| *l)
    }

    /// The most preferred of the offered fourccs, with its layout.
    pub fn choose(offered: &[[u8; 4]]) -> Option<([u8; 4], PixelLayout)> {
        Self::PREFERENCE
            .iter()
            .find_map(|(layout, codes)| offered.iter().find(|f| codes.contains(f)).map(|f| (*f, *layout)))
    }
}

/// Whether `bytes` is a JPEG cut short: it starts as one (SOI, `FF D8`) but does not end with
/// its end-of-image marker (`FF D9`, padding after it allowed). The decoder fills what a cut
/// JPEG lacks with grey and reports success; a camera that hung up mid-frame must be an error.
///
/// ```
/// use hephaestus_webcam::truncated_jpeg;
/// assert!(truncated_jpeg(&[0xFF, 0xD8, 0xFF, 0xE0, 1, 2, 3]));
/// assert!(!truncated_jpeg(&[0xFF, 0xD8, 9, 0xFF, 0xD9, 0, 0]));
/// assert!(!truncated_jpeg(b"\x89PNG"));
/// ```
pub fn truncated_jpeg(bytes: &[u8]) -> bool {
    if !bytes.starts_with(&[0xFF, 0xD8]) {
        return false;
    }
    let end = bytes
        .iter()
        .rposition(|&b| !matches!(b, 0x00 | b'\r' | b'\n'))
        .map_or(0, |i| i + 1);
    !bytes[..end].ends_with(&[0xFF, 0xD9])
}

/// Decode one frame of `layout`, `width` × `height` pixels with `stride` bytes per row
/// (ignored for JPEG), into RGB.
pub fn decode(
    layout: PixelLayout,
    width: u32,
    height: u32,
    stride: usize,
    bytes: &[u8],
) -> Result<RgbImage, WebcamError> {
    let (w, h) = (width as usize, height as usize);
    let packed = |bpp: usize| -> Result<(), WebcamError> {
        let row = w * bpp;
        if stride < row || bytes.len() < stride * (h.max(1) - 1) + row {
            return Err(WebcamError::Decode(format!(
                "{} bytes for {w}×{h} at {stride} bytes a row",
                bytes.len()
            )));
        }
        Ok(())
    };
    match layout {
        PixelLayout::Yuyv => {
            if w % 2 != 0 {
                return Err(WebcamError::Decode(format!("YUYV needs an even width, not {w}")));
            }
            packed(2)?;
            let mut out = vec![0u8; w * h * 3];
            for (y, dst) in out.chunks_exact_mut(w * 3).enumerate() {
                let src = &bytes[y * stride..y * stride + w * 2];
                for (s, d) in src.chunks_exact(4).zip(dst.chunks_exact_mut(6)) {
                    let (u, v) = (s[1], s[3]);
                    d[..3].copy_from_slice(&yuv_to_rgb(s[0], u, v));
                    d[3..].copy_from_slice(&yuv_to_rgb(s[2], u, v));
                }
            }
            Ok(RgbImage::from_raw(width, height, out).expect("sized above"))
        }
        PixelLayout::Rgb24 | PixelLayout::Bgr24 => {
            packed(3)?;
            let mut out = Vec::with_capacity(w * h * 3);
            for y in 0..h {
                let row = &bytes[y * stride..y * stride + w * 3];
                if layout == PixelLayout::Rgb24 {
                    out.extend_from_slice(row);
                } else {
                    out.extend(row.chunks_exact(3).flat_map(|p| [p[2], p[1], p[0]]));
                }
            }
            Ok(RgbImage::from_raw(width, height, out).expect("sized above"))
        }
        PixelLayout::Jpeg => {
            if truncated_jpeg(bytes) {
                return Err(WebcamError::Decode(format!(
                    "a JPEG cut short ({} bytes, no end marker)",
                    bytes.len()
                )));
            }
            let img = image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
                .map_err(WebcamError::from)?
                .into_rgb8();
            if img.dimensions() != (width, height) {
                return Err(WebcamError::Decode(format!(
                    "JPEG of {}×{}, expected {width}×{height}",
                    img.width(),
                    img.height()
                )));
            }
            Ok(img)
        }
    }
}

/// BT.601 limited-range YCbCr to RGB, in 16.16 fixed point.
fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = (i32::from(y) - 16) * 76_284; // 1.164 · 65536
    let d = i32::from(u) - 128;
    let e = i32::from(v) - 128;
    let clamp = |x: i32| ((x + 32_768) >> 16).clamp(0, 255) as u8;
    [
        clamp(c + 104_595 * e),             // 1.596
        clamp(c - 25_690 * d - 53_281 * e), // 0.392, 0.813
        clamp(c + 132_186 * d),             // 2.017
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RGB to BT.601 limited-range YCbCr, the textbook way, for round trips.
    fn rgb_to_yuv([r, g, b]: [u8; 3]) -> (u8, u8, u8) {
        let (r, g, b) = (f64::from(r), f64::from(g), f64::from(b));
        let y = 16.0 + 0.257 * r + 0.504 * g + 0.098 * b;
        let u = 128.0 - 0.148 * r - 0.291 * g + 0.439 * b;
        let v = 128.0 + 0.439 * r - 0.368 * g - 0.071 * b;
        (y.round() as u8, u.round() as u8, v.round() as u8)
    }

    #[test]
    fn limited_range_extremes() {
        assert_eq!(yuv_to_rgb(16, 128, 128), [0, 0, 0]);
        assert_eq!(yuv_to_rgb(235, 128, 128), [255, 255, 255]);
        assert_eq!(yuv_to_rgb(126, 128, 128), [128, 128, 128]);
    }

    #[test]
    fn yuyv_round_trips_colours_within_rounding() {
        let colours = [
            [150, 28, 36],
            [155, 78, 28],
            [145, 135, 26],
            [62, 135, 48],
            [200, 200, 200],
        ];
        for c in colours {
            let (y, u, v) = rgb_to_yuv(c);
            let back = yuv_to_rgb(y, u, v);
            for k in 0..3 {
                assert!(
                    (i32::from(back[k]) - i32::from(c[k])).abs() <= 3,
                    "{c:?} → {back:?}"
                );
            }
        }
    }

    #[test]
    fn yuyv_frame_with_padded_rows() {
        // 4×2 pixels, rows padded to 12 bytes: left pair red, right pair green.
        let (r, g) = (rgb_to_yuv([150, 28, 36]), rgb_to_yuv([62, 135, 48]));
        let row = [r.0, r.1, r.0, r.2, g.0, g.1, g.0, g.2, 0xEE, 0xEE, 0xEE, 0xEE];
        let bytes: Vec<u8> = row.iter().chain(row.iter()).copied().collect();
        let img = decode(PixelLayout::Yuyv, 4, 2, 12, &bytes).unwrap();
        for y in 0..2 {
            assert!(img.get_pixel(1, y)[0] > 140 && img.get_pixel(1, y)[1] < 40);
            assert!(img.get_pixel(2, y)[1] > 125 && img.get_pixel(2, y)[0] < 70);
        }
    }

    #[test]
    fn bgr_is_swapped_and_rgb_copied() {
        let bytes = [1, 2, 3, 4, 5, 6];
        let bgr = decode(PixelLayout::Bgr24, 2, 1, 6, &bytes).unwrap();
        assert_eq!(bgr.as_raw(), &vec![3, 2, 1, 6, 5, 4]);
        let rgb = decode(PixelLayout::Rgb24, 2, 1, 6, &bytes).unwrap();
        assert_eq!(rgb.as_raw(), &bytes.to_vec());
    }

    #[test]
    fn jpeg_frames_decode_to_their_picture() {
        let img = RgbImage::from_fn(64, 48, |x, _| {
            if x < 32 {
                image::Rgb([200, 30, 30])
            } else {
                image::Rgb([30, 160, 40])
            }
        });
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode_image(&img)
            .unwrap();
        let back = decode(PixelLayout::Jpeg, 64, 48, 0, &jpeg).unwrap();
        let (a, b) = (back.get_pixel(10, 20), back.get_pixel(50, 20));
        assert!(a[0] > 180 && a[1] < 50, "{a:?}");
        assert!(b[1] > 140 && b[0] < 50, "{b:?}");
        // A frame of another size, or not a JPEG at all, is an error, not a panic.
        assert!(matches!(
            decode(PixelLayout::Jpeg, 640, 480, 0, &jpeg),
            Err(WebcamError::Decode(_))
        ));
        assert!(matches!(
            decode(PixelLayout::Jpeg, 64, 48, 0, &[0xFF, 0xD8, 1, 2, 0xFF, 0xD9]),
            Err(WebcamError::Image(_))
        ));
        // Half a frame (which the decoder may fill with grey and accept): refused, said so.
        let half = &jpeg[..jpeg.len() / 2];
        match decode(PixelLayout::Jpeg, 64, 48, 0, half) {
            Err(WebcamError::Decode(why)) => assert!(why.contains("cut short"), "{why}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn short_or_odd_buffers_are_errors() {
        assert!(decode(PixelLayout::Yuyv, 4, 2, 8, &[0; 15]).is_err());
        assert!(decode(PixelLayout::Yuyv, 3, 2, 6, &[0; 12]).is_err());
        assert!(decode(PixelLayout::Rgb24, 2, 2, 5, &[0; 12]).is_err());
    }

    #[test]
    fn uncompressed_formats_are_preferred() {
        let offered = [*b"MJPG", *b"YUYV"];
        assert_eq!(PixelLayout::choose(&offered), Some((*b"YUYV", PixelLayout::Yuyv)));
        assert_eq!(
            PixelLayout::choose(&[*b"JPEG"]),
            Some((*b"JPEG", PixelLayout::Jpeg))
        );
        assert_eq!(PixelLayout::choose(&[*b"NV12", *b"H264"]), None);
        assert_eq!(PixelLayout::from_fourcc(*b"BGR3"), Some(PixelLayout::Bgr24));
    }
}
