//! The texture of an adapted head, from the photos its views file names.
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::Adaptation;
use face_core::camera::View;
use face_core::io::definition::LoadedModel;
use face_core::io::resolve::Resolved;
use face_core::io::views::ViewsFile;
use face_core::texture::{Photo, Texture, mirror_plane, texture};

use crate::Failure;

/// A texture and how it was made.
pub(crate) struct Made {
    pub texture: Texture,
    /// The photos it was made from.
    pub photos: Vec<&'static str>,
    pub seconds: f64,
}

/// The texture of `a` from the photos `views` names where their view has
/// points (a view without points has no measured camera); `None` where
/// it names none, and `None` with a warning where the model has no UVs or
/// no named photo can be read. A photo that cannot be read, or whose size
/// is not the views file's, is left out with a warning.
pub(crate) fn make(
    model: &LoadedModel,
    views: &ViewsFile,
    resolved: &Resolved,
    a: &Adaptation,
    size: u32,
) -> Result<(Option<Made>, Vec<String>), Failure> {
    let t0 = Instant::now();
    let named = (0..2).any(|k| views.images[k].is_some() && !views.points[k].is_empty());
    if !named {
        return Ok((None, Vec::new()));
    }
    if model.model.mesh.uvs.is_none() {
        return Ok((
            None,
            vec!["no texture: the model's mesh has no texture coordinates (UVs)".into()],
        ));
    }
    let mut warnings = Vec::new();
    let mut images = Vec::new();
    let mut names = Vec::new();
    let mut cameras = Vec::new();
    for (k, (view, name)) in [(View::Front, "front"), (View::Profile, "profile")]
        .into_iter()
        .enumerate()
    {
        let Some(path) = &views.images[k] else {
            continue;
        };
        if views.points[k].is_empty() {
            continue;
        }
        // The texture is an extra: a photo that cannot be used costs a
        // warning, not the head.
        let photo = match face_detect::photo::read_photo(path) {
            Ok(p) => p,
            Err(e) => {
                warnings.push(format!("no texture from the {name} photo: {e}"));
                continue;
            }
        };
        let size_px = [photo.width(), photo.height()];
        if let Some(given) = views.sizes[k]
            && given != size_px
        {
            warnings.push(format!(
                "no texture from the {name} photo: {} is {} x {} pixels, but the views file's {name}.size_px is {} x {}: its points and camera are not this photo's",
                path.display(),
                size_px[0],
                size_px[1],
                given[0],
                given[1]
            ));
            continue;
        }
        images.push(photo);
        names.push(name);
        cameras.push(*resolved.views.rig.camera(view));
    }
    if images.is_empty() {
        return Ok((None, warnings));
    }
    let photos: Vec<Photo> = images
        .iter()
        .zip(&cameras)
        .map(|(image, &camera)| Photo { camera, image })
        .collect();
    let mesh = &model.model.mesh;
    let texture = texture(
        &mesh.triangles,
        mesh.uvs.as_ref(),
        &a.vertices,
        mirror_plane(&model.model, a).as_ref(),
        &photos,
        size,
    )
    .map_err(|e| Failure::Internal(anyhow!("the texture: {e}")))?;
    Ok((
        Some(Made {
            texture,
            photos: names,
            seconds: t0.elapsed().as_secs_f64(),
        }),
        warnings,
    ))
}
