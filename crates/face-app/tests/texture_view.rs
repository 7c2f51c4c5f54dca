//! The 3D view's "Texture" toggle in the real app (egui_kittest with wgpu,
//! as `tests/app.rs`): the head is drawn with the texture the export makes
//! from the photos, made off the UI thread, and made again only once a drag
//! of a point has ended.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::time::{Duration, Instant};

use common::*;
use egui::vec2;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use face_app::FaceApp;
use face_app::document::{Mark, slot};
use face_core::camera::View;
use image::RgbaImage;

/// The grey head's albedo in `viewport.wgsl` (`fs_mesh`), sRGB bytes.
const GREY_ALBEDO: [f64; 3] = [0.86 * 255.0, 0.72 * 255.0, 0.63 * 255.0];

/// The 3D view as rendered now.
fn view_3d(h: &mut Harness<'_, FaceApp>) -> RgbaImage {
    let image = h.render().unwrap();
    let rect = face_app::panels::view_3d_rect(&h.ctx).unwrap();
    let ppp = h.ctx.pixels_per_point();
    let (x, y) = ((rect.min.x * ppp) as u32, (rect.min.y * ppp) as u32);
    let (w, hh) = ((rect.width() * ppp) as u32, (rect.height() * ppp) as u32);
    image::imageops::crop_imm(&image, x, y, w, hh).to_image()
}

/// Runs frames until the view's texture is made (its thread done).
fn wait_for_texture(h: &mut Harness<'_, FaceApp>) {
    let start = Instant::now();
    while h.state().texturing() || h.state().view_skin().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no texture after two minutes: {:?}",
            h.state().view_texture_made().warnings
        );
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.run_steps(2);
}

/// The mean sRGB colour of the front photo's skin: its pixels within the
/// box of its marks that are red over blue as skin is (not the grey
/// background, nor the dark eyes and nostrils).
fn photo_skin(h: &Harness<'_, FaceApp>) -> [f64; 3] {
    let doc = h.state().document();
    let path = doc.photos[slot(View::Front)].clone().unwrap();
    let photo = face_app::photo::read_photo(&path).unwrap();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for mark in doc.marks[slot(View::Front)].values() {
        if let Mark::At(p) = mark {
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
    }
    let (mut sum, mut n) = ([0.0; 3], 0.0);
    for y in lo[1] as u32..hi[1] as u32 {
        for x in lo[0] as u32..hi[0] as u32 {
            let p = photo.get_pixel(x, y);
            if p[0] as f64 - p[2] as f64 > 30.0 && p[0] > 90 {
                (0..3).for_each(|c| sum[c] += p[c] as f64);
                n += 1.0;
            }
        }
    }
    assert!(n > 1000.0, "{n} skin pixels in the front photo");
    sum.map(|s| s / n)
}

#[test]
fn the_texture_toggle_draws_the_head_with_the_photos_skin_made_again_after_a_drag() {
    let dir = scratch("texture");
    let mut h = app(Some(example()), &dir);
    h.run_steps(2);
    let grey = view_3d(&mut h);
    assert!(h.state().view_skin().is_none() && !h.state().texturing());

    // The toggle, as the user turns it on.
    h.get_by_label("Texture").click();
    h.run_steps(1);
    assert!(h.state().ui.textured);
    assert!(h.state().texturing(), "no texture is being made");
    wait_for_texture(&mut h);
    let made = h.state().view_texture_made();
    assert!(made.warnings.is_empty(), "{:?}", made.warnings);
    let ms = made.made_ms.unwrap();
    eprintln!(
        "the view's texture ({0} x {0}, the photos read) took {ms:.0} ms",
        face_app::app::VIEW_SIDE
    );
    let textured = view_3d(&mut h);
    egui_kittest::image_snapshot(&textured, "view_3d_textured");

    // Where the grey view shows the lit head (its albedo's hue: not the
    // background, the inside nor the points' dots), the textured view is
    // the texture's colour times the same shading: the ratio of the two
    // gives the texture's colour back.
    let (mut sum, mut n, mut changed) = ([0.0; 3], 0.0, 0.0);
    for (g, t) in grey.pixels().zip(textured.pixels()) {
        let g = [g[0] as f64, g[1] as f64, g[2] as f64];
        let lit = g[0] > 60.0
            && (g[1] / g[0] - 0.72 / 0.86).abs() < 0.02
            && (g[2] / g[0] - 0.63 / 0.86).abs() < 0.02;
        if !lit {
            continue;
        }
        for c in 0..3 {
            sum[c] += t[c] as f64 / g[c] * GREY_ALBEDO[c];
        }
        n += 1.0;
        if (0..3).any(|c| (t[c] as f64 - g[c]).abs() > 12.0) {
            changed += 1.0;
        }
    }
    let pixels = (grey.width() * grey.height()) as f64;
    assert!(n > 0.2 * pixels, "the head covers {n} of {pixels} pixels");
    let albedo = sum.map(|s| s / n);
    let skin = photo_skin(&h);
    eprintln!("texture seen on the head {albedo:.0?}, the photo's skin {skin:.0?}");
    let off = |a: [f64; 3], b: [f64; 3]| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max);
    // The photo's skin, not the grey albedo, within a few levels (the
    // head's texture also carries the neck and the back of the head).
    assert!(
        off(albedo, skin) < 20.0,
        "the head's texture {albedo:.0?} is not the photo's skin {skin:.0?}"
    );
    assert!(
        off(albedo, skin) < 0.5 * off(GREY_ALBEDO, skin),
        "the head's texture {albedo:.0?} is nearer the grey albedo than the photo's skin {skin:.0?}"
    );
    assert!(
        changed > 0.3 * n,
        "only {changed} of {n} head pixels differ from the grey head"
    );

    // A drag of a point: no texture is made during it, the last one stays
    // shown; once it ends, one is made for the new head.
    let before = h.state().view_skin().unwrap().clone();
    let at = h.state().mark_on_screen(View::Front, "chin").unwrap();
    h.hover_at(at);
    h.step();
    h.drag_at(at);
    h.step();
    for i in 1..=6 {
        h.hover_at(at + vec2(0.0, 2.0 * i as f32));
        h.step();
        assert!(!h.state().texturing(), "a texture is made during the drag");
        let shown = h.state().view_skin().expect("the texture stays shown");
        assert!(std::sync::Arc::ptr_eq(shown, &before));
    }
    h.drop_at(at + vec2(0.0, 12.0));
    h.step();
    assert!(h.state().texturing(), "no texture is made after the drag");
    assert!(
        h.state()
            .view_skin()
            .is_some_and(|s| std::sync::Arc::ptr_eq(s, &before))
    );
    wait_for_texture(&mut h);
    assert!(!std::sync::Arc::ptr_eq(
        h.state().view_skin().unwrap(),
        &before
    ));

    // Another front photo: the old one's skin is not shown on the head
    // while the new one's is made.
    let last = h.state().view_skin().unwrap().clone();
    let other = dir.join("front-other.png");
    let front = h.state().history.doc.photos[0].clone().unwrap();
    image::open(&front).unwrap().fliph().save(&other).unwrap();
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, face_app::app::Command::OpenPhoto(View::Front, other));
    settle(&mut h);
    assert!(
        h.state()
            .view_skin()
            .is_none_or(|s| !std::sync::Arc::ptr_eq(s, &last)),
        "the old photo's skin is shown on the new photo's head"
    );
    wait_for_texture(&mut h);
    assert!(h.state().view_skin().is_some());

    // Off: the grey head again, as it was drawn before.
    h.get_by_label("Texture").click();
    h.run_steps(2);
    assert!(h.state().view_skin().is_none());
}

#[test]
fn the_texture_toggle_is_disabled_without_photos() {
    let dir = scratch("texture-none");
    let mut h = app(None, &dir);
    h.run_steps(2);
    let reason = h.state().texture_unavailable();
    assert!(reason.is_some_and(|r| r.contains("photos")), "{reason:?}");
    let toggle = h.get_by_label("Texture");
    assert!(
        toggle.accesskit_node().is_disabled(),
        "the toggle is enabled without photos"
    );
}
