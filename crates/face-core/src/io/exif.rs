//! A photo's focal length from its EXIF data: the guess the camera
//! estimate starts from.
use std::path::Path;

/// A focal length read from a photo's EXIF data.
#[derive(Clone, Debug, PartialEq)]
pub struct FocalFromExif {
    /// The focal length in pixels of the image as stored.
    pub focal_px: f64,
    /// Where it came from, in words (for the report).
    pub source: String,
}

/// The diagonal of the 35 mm film frame (36 x 24 mm).
const FILM_DIAGONAL_MM: f64 = 43.267;

/// The focal length in pixels of a lens of `mm` (35 mm equivalent) on an
/// image of `size_px`: the film frame's diagonal spans the image's.
pub fn focal_px_of_lens(mm: f64, size_px: [u32; 2]) -> f64 {
    mm / FILM_DIAGONAL_MM * (size_px[0] as f64).hypot(size_px[1] as f64)
}

/// The inverse of [`focal_px_of_lens`]: the 35 mm equivalent of a focal
/// length in pixels.
pub fn lens_mm_of_focal(focal_px: f64, size_px: [u32; 2]) -> f64 {
    focal_px / (size_px[0] as f64).hypot(size_px[1] as f64) * FILM_DIAGONAL_MM
}

/// The focal length of `path`'s image of `size_px` (upright or not: the
/// diagonal is the same), from `FocalLengthIn35mmFilm`, or from
/// `FocalLength` and the sensor's resolution (`FocalPlaneXResolution`,
/// `FocalPlaneResolutionUnit`). `None` where the photo holds neither, or
/// cannot be read.
pub fn focal_from_exif(path: &Path, size_px: [u32; 2]) -> Option<FocalFromExif> {
    let file = super::read::open_regular(path).ok()?;
    // EXIF sits in the first 64 KiB of a JPEG (APP1 is at most that long).
    let mut reader = std::io::BufReader::new(std::io::Read::take(file, 1 << 20));
    let exif = exif::Reader::new().read_from_container(&mut reader).ok()?;
    focal_of(&exif, size_px)
}

/// `jpeg` with an EXIF segment (APP1) of `fields` right after its start
/// marker: how the example photos carry their lens, and what tests read.
pub fn with_exif(jpeg: &[u8], fields: &[exif::Field]) -> Result<Vec<u8>, String> {
    if !jpeg.starts_with(&[0xFF, 0xD8]) {
        return Err("not a JPEG (no start-of-image marker)".into());
    }
    let mut writer = exif::experimental::Writer::new();
    for f in fields {
        writer.push_field(f);
    }
    let mut tiff = std::io::Cursor::new(Vec::new());
    writer.write(&mut tiff, false).map_err(|e| e.to_string())?;
    let tiff = tiff.into_inner();
    let length = u16::try_from(tiff.len() + 8).map_err(|_| "the EXIF data is too long")?;
    let mut app1 = vec![0xFF, 0xE1];
    app1.extend_from_slice(&length.to_be_bytes());
    app1.extend_from_slice(b"Exif\0\0");
    app1.extend_from_slice(&tiff);
    Ok([&jpeg[..2], &app1, &jpeg[2..]].concat())
}

fn focal_of(exif: &exif::Exif, size_px: [u32; 2]) -> Option<FocalFromExif> {
    let field = |tag| exif.get_field(tag, exif::In::PRIMARY);
    let rational = |tag| match &field(tag)?.value {
        exif::Value::Rational(v) => v.first().map(|r| r.to_f64()),
        _ => None,
    };
    if let Some(mm) = field(exif::Tag::FocalLengthIn35mmFilm).and_then(|f| f.value.get_uint(0))
        && mm > 0
    {
        return Some(FocalFromExif {
            focal_px: focal_px_of_lens(mm as f64, size_px),
            source: format!("EXIF FocalLengthIn35mmFilm {mm} mm"),
        });
    }
    let mm = rational(exif::Tag::FocalLength).filter(|v| v.is_finite() && *v > 0.0)?;
    let per_unit =
        rational(exif::Tag::FocalPlaneXResolution).filter(|v| v.is_finite() && *v > 0.0)?;
    let unit_mm = match field(exif::Tag::FocalPlaneResolutionUnit).and_then(|f| f.value.get_uint(0))
    {
        Some(3) => 10.0,
        Some(4) => 1.0,
        Some(5) => 0.001,
        _ => 25.4,
    };
    // The resolution is of the sensor's full image; a smaller stored image
    // scales the focal length with it.
    let full = field(exif::Tag::PixelXDimension).and_then(|f| f.value.get_uint(0));
    let resized = match full {
        Some(w) if w > 0 => size_px[0].max(size_px[1]) as f64 / w.max(1) as f64,
        _ => 1.0,
    };
    let resized = if (0.05..=20.0).contains(&resized) {
        resized
    } else {
        1.0
    };
    let focal_px = mm * per_unit / unit_mm * resized;
    (focal_px.is_finite() && focal_px > 0.0).then(|| FocalFromExif {
        focal_px,
        source: format!("EXIF FocalLength {mm:.2} mm and the sensor's resolution"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The markers of a JPEG (start, an APP1 segment with the given EXIF
    /// fields, end): what the EXIF reader looks at.
    fn jpeg_with(fields: &[exif::Field]) -> Vec<u8> {
        with_exif(&[0xFF, 0xD8, 0xFF, 0xD9], fields).unwrap()
    }

    fn field(tag: exif::Tag, value: exif::Value) -> exif::Field {
        exif::Field {
            tag,
            ifd_num: exif::In::PRIMARY,
            value,
        }
    }

    fn focal_in(bytes: &[u8], size: [u32; 2]) -> Option<FocalFromExif> {
        let path = std::env::temp_dir().join(format!(
            "face-core-exif-{}-{}.jpg",
            std::process::id(),
            bytes.len()
        ));
        std::fs::write(&path, bytes).unwrap();
        let f = focal_from_exif(&path, size);
        std::fs::remove_file(&path).unwrap();
        f
    }

    #[test]
    fn the_35mm_equivalent_gives_the_focal_in_pixels() {
        let jpeg = jpeg_with(&[field(
            exif::Tag::FocalLengthIn35mmFilm,
            exif::Value::Short(vec![26]),
        )]);
        let f = focal_in(&jpeg, [3024, 4032]).unwrap();
        // 26 mm on a 3024 x 4032 photo: 26 / 43.267 * 5040.
        assert!((f.focal_px - 3028.6).abs() < 0.5, "{f:?}");
        assert!(f.source.contains("26 mm"));
    }

    #[test]
    fn the_focal_length_with_the_sensor_resolution() {
        let r = |n: u32, d: u32| exif::Value::Rational(vec![exif::Rational { num: n, denom: d }]);
        // 4.25 mm on a sensor of 1000 px per mm: 4250 px.
        let jpeg = jpeg_with(&[
            field(exif::Tag::FocalLength, r(425, 100)),
            field(exif::Tag::FocalPlaneXResolution, r(1000, 1)),
            field(
                exif::Tag::FocalPlaneResolutionUnit,
                exif::Value::Short(vec![4]),
            ),
        ]);
        let f = focal_in(&jpeg, [3024, 4032]).unwrap();
        assert!((f.focal_px - 4250.0).abs() < 1e-6, "{f:?}");
        // The focal length alone (no sensor size) is no guess.
        let alone = jpeg_with(&[field(exif::Tag::FocalLength, r(425, 100))]);
        assert_eq!(focal_in(&alone, [3024, 4032]), None);
    }

    #[test]
    fn no_exif_no_guess() {
        assert_eq!(focal_in(&[0xFF, 0xD8, 0xFF, 0xD9], [8, 8]), None);
        assert_eq!(
            focal_from_exif(Path::new("/nonexistent/photo.jpg"), [8, 8]),
            None
        );
    }
}
