//! Reading a photo: JPEG or PNG, turned upright by its EXIF orientation
//! (the app, the CLI and the detector all read photos here).
//! Only a regular file of at most [`DATA_LIMIT`] bytes is read, and only a
//! photo of at most [`MAX_MEGAPIXELS`] is decoded: a small file that
//! declares a huge image costs an error, not gigabytes.
use std::path::Path;

use face_core::io::read::{DATA_LIMIT, read_bytes};
use image::{DynamicImage, ImageReader, Limits, RgbaImage};

/// The largest photo read, in megapixels (phones take up to 50).
pub const MAX_MEGAPIXELS: u64 = 100;

/// The most bytes the decoder may allocate: a photo of [`MAX_MEGAPIXELS`]
/// in 16-bit RGBA, with room for the decoder's own buffers.
const MAX_DECODER_ALLOC: u64 = 1 << 30;

/// Reads `path` and applies its EXIF orientation; the error names the file.
pub fn read_photo(path: &Path) -> Result<RgbaImage, String> {
    let bytes = read_bytes(path, DATA_LIMIT).map_err(|e| e.to_string())?;
    decode_photo(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// The front and profile photos at `paths` for a texture, each where it
/// reads and has the size its marks were placed on (`sizes`, where known);
/// one that does not is left out, with a warning that names it and why.
pub fn read_for_texture(
    paths: [Option<&Path>; 2],
    sizes: [Option<[u32; 2]>; 2],
) -> ([Option<RgbaImage>; 2], Vec<String>) {
    let mut warnings = Vec::new();
    let mut photos = [None, None];
    for (k, name) in ["front", "profile"].into_iter().enumerate() {
        let Some(path) = paths[k] else { continue };
        let photo = match read_photo(path) {
            Ok(p) => p,
            Err(e) => {
                warnings.push(format!("no texture from the {name} photo: {e}"));
                continue;
            }
        };
        let size = [photo.width(), photo.height()];
        if let Some(given) = sizes[k]
            && given != size
        {
            warnings.push(format!(
                "no texture from the {name} photo: {} is {} x {} pixels, but its marks were placed on {} x {} ({name}.size_px): they are not this photo's",
                path.display(),
                size[0],
                size[1],
                given[0],
                given[1]
            ));
            continue;
        }
        photos[k] = Some(photo);
    }
    (photos, warnings)
}

/// Decodes photo bytes (see [`read_photo`]); the size is checked from the
/// header before any pixel is decoded.
pub fn decode_photo(bytes: &[u8]) -> Result<RgbaImage, String> {
    let format = image::guess_format(bytes).map_err(|_| "not a JPEG or PNG image".to_string())?;
    if !matches!(format, image::ImageFormat::Jpeg | image::ImageFormat::Png) {
        return Err(format!("{format:?} images are not supported (JPEG or PNG)"));
    }
    // The JPEG decoder fills a truncated file with grey without a word:
    // a whole JPEG ends with the end-of-image marker.
    let end = bytes.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
    if format == image::ImageFormat::Jpeg && !bytes[..end].ends_with(&[0xFF, 0xD9]) {
        return Err("the JPEG is truncated (it has no end-of-image marker)".into());
    }
    let cannot = |e: image::ImageError| format!("cannot decode the {format:?} image: {e}");
    let reader = |limits| {
        let mut r = ImageReader::with_format(std::io::Cursor::new(bytes), format);
        r.limits(limits);
        r
    };
    // The header alone (no limits needed: nothing is allocated for pixels).
    let (w, h) = reader(Limits::no_limits())
        .into_dimensions()
        .map_err(cannot)?;
    if u64::from(w) * u64::from(h) > MAX_MEGAPIXELS * 1_000_000 {
        return Err(format!(
            "the photo is {w} x {h} pixels; the app opens photos of at most {MAX_MEGAPIXELS} megapixels"
        ));
    }
    let mut limits = Limits::default();
    limits.max_alloc = Some(MAX_DECODER_ALLOC);
    let img = reader(limits).decode().map_err(cannot)?;
    Ok(upright(img, orientation(bytes)).to_rgba8())
}

/// The EXIF orientation tag (1 to 8; 1 where there is none).
fn orientation(bytes: &[u8]) -> u32 {
    let mut cursor = std::io::Cursor::new(bytes);
    exif::Reader::new()
        .read_from_container(&mut cursor)
        .ok()
        .and_then(|e| {
            e.get_field(exif::Tag::Orientation, exif::In::PRIMARY)
                .and_then(|f| f.value.get_uint(0))
        })
        .unwrap_or(1)
}

/// Turns an image stored with EXIF `orientation` upright.
pub fn upright(img: DynamicImage, orientation: u32) -> DynamicImage {
    match orientation {
        2 => img.fliph(),
        3 => img.rotate180(),
        4 => img.flipv(),
        5 => img.rotate90().fliph(),
        6 => img.rotate90(),
        7 => img.rotate270().fliph(),
        8 => img.rotate270(),
        _ => img,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 x 2 image whose top-left pixel is marked.
    fn marked() -> DynamicImage {
        let mut img = RgbaImage::new(3, 2);
        img.put_pixel(0, 0, image::Rgba([255, 0, 0, 255]));
        DynamicImage::ImageRgba8(img)
    }

    #[test]
    fn every_exif_orientation_ends_upright() {
        // Where the stored top-left pixel shows once upright (EXIF 2.3, Orientation).
        let expected = [
            (1, (0, 0), (3, 2)),
            (2, (2, 0), (3, 2)),
            (3, (2, 1), (3, 2)),
            (4, (0, 1), (3, 2)),
            (5, (0, 0), (2, 3)),
            (6, (1, 0), (2, 3)),
            (7, (1, 2), (2, 3)),
            (8, (0, 2), (2, 3)),
        ];
        for (o, (x, y), (w, h)) in expected {
            let img = upright(marked(), o).to_rgba8();
            assert_eq!(img.dimensions(), (w, h), "orientation {o}");
            assert_eq!(img.get_pixel(x, y)[0], 255, "orientation {o}");
        }
    }

    #[test]
    fn a_jpeg_with_exif_orientation_6_is_turned_upright() {
        // 30 x 20 stored, red top-left block; "rotate 90 degrees clockwise to view".
        let stored = image::RgbImage::from_fn(30, 20, |x, y| {
            if x < 10 && y < 10 {
                image::Rgb([255, 0, 0])
            } else {
                image::Rgb([0, 0, 255])
            }
        });
        let mut jpeg = Vec::new();
        stored
            .write_to(
                &mut std::io::Cursor::new(&mut jpeg),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
        let field = exif::Field {
            tag: exif::Tag::Orientation,
            ifd_num: exif::In::PRIMARY,
            value: exif::Value::Short(vec![6]),
        };
        let with_exif = face_core::io::exif::with_exif(&jpeg, &[field]).unwrap();
        assert_eq!(orientation(&with_exif), 6);
        let img = decode_photo(&with_exif).unwrap();
        assert_eq!(img.dimensions(), (20, 30));
        let p = img.get_pixel(15, 5);
        assert!(
            p[0] > 200 && p[2] < 80,
            "the red block is not top-right: {p:?}"
        );
        assert_eq!(orientation(&jpeg), 1, "no EXIF: as stored");
    }

    #[test]
    fn bad_bytes_are_refused_with_a_reason() {
        assert!(
            decode_photo(b"hello")
                .unwrap_err()
                .contains("not a JPEG or PNG")
        );
        let mut png = Vec::new();
        marked()
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        assert!(decode_photo(&png).is_ok());
        let e = decode_photo(&png[..png.len() / 2]).unwrap_err();
        assert!(e.contains("cannot decode"), "{e}");
        let mut jpeg = Vec::new();
        marked()
            .to_rgb8()
            .write_to(
                &mut std::io::Cursor::new(&mut jpeg),
                image::ImageFormat::Jpeg,
            )
            .unwrap();
        assert!(decode_photo(&jpeg).is_ok());
        let e = decode_photo(&jpeg[..jpeg.len() - 10]).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
    }
}
