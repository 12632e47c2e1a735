//! The masks a person tunes colour bands by (the paper's Fig. 4): a frame's pixels of one
//! class (or of every class) in that class's colour, the rest dark.

use hephaestus_vision::Detector;
use image::{Rgb, RgbImage};

use crate::error::ApiError;

/// The pixels of `frame` that `detector` puts in class `only` (every class when `None`), each
/// in its class's display colour on black; `None` when no class has that name.
pub(crate) fn mask(frame: &RgbImage, detector: &Detector, only: Option<&str>) -> Option<RgbImage> {
    let classes = &detector.config().classes;
    let wanted = match only {
        Some(name) => Some(1 + classes.iter().position(|c| c.name == name)? as u8),
        None => None,
    };
    let colors: Vec<[u8; 3]> = classes.iter().map(|c| c.display_rgb()).collect();
    let labels = detector.labels(frame);
    let mut out = RgbImage::new(frame.width(), frame.height());
    for (px, &label) in out.pixels_mut().zip(&labels) {
        if label > 0 && wanted.is_none_or(|w| w == label) {
            *px = Rgb(colors[label as usize - 1]);
        }
    }
    Some(out)
}

/// `image` as a PNG, compressed fast (a mask is mostly black).
pub(crate) fn png(image: &RgbImage) -> Result<Vec<u8>, ApiError> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new_with_quality(
        &mut out,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::NoFilter,
    )
    .write_image(
        image.as_raw(),
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgb8,
    )
    .map_err(ApiError::Encode)?;
    Ok(out)
}
