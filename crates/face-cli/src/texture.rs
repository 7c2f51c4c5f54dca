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
    // A view without points has no measured camera.
    let paths: [Option<&std::path::Path>; 2] = std::array::from_fn(|k| {
        views.images[k]
            .as_deref()
            .filter(|_| !views.points[k].is_empty())
    });
    if paths.iter().all(Option::is_none) {
        return Ok((None, Vec::new()));
    }
    if model.model.mesh.uvs.is_none() {
        return Ok((
            None,
            vec!["no texture: the model's mesh has no texture coordinates (UVs)".into()],
        ));
    }
    let (read, warnings) = face_detect::photo::read_for_texture(paths, views.sizes);
    let mut images = Vec::new();
    let mut names = Vec::new();
    let mut cameras = Vec::new();
    for ((photo, view), name) in read
        .into_iter()
        .zip([View::Front, View::Profile])
        .zip(["front", "profile"])
    {
        if let Some(photo) = photo {
            images.push(photo);
            names.push(name);
            cameras.push(*resolved.views.rig.camera(view));
        }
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
