//! Photos are read off the UI thread, and only what is safe to read: a
//! FIFO is refused at once (it used to freeze the window before it ever
//! painted), a small PNG declaring a huge image is refused from its
//! header, and while a photo loads the window keeps running frames.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;
use egui_kittest::Harness;
use face_app::FaceApp;
use face_app::app::{Command, Pick};
use face_core::camera::View;

/// Opens `path` as the front photo and runs frames until an error shows,
/// for at most two seconds; returns the error and how long opening took.
fn open_until_error(h: &mut Harness<'_, FaceApp>, path: &Path) -> (Option<String>, Duration) {
    let ctx = h.ctx.clone();
    let start = Instant::now();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, path.to_path_buf()));
    let opened_in = start.elapsed();
    while h.state().last_error().is_none() && start.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(5));
        h.step();
    }
    (h.state().last_error().map(str::to_string), opened_in)
}

#[cfg(unix)]
#[test]
fn a_fifo_given_as_a_photo_is_refused_at_once_and_the_window_keeps_running() {
    use std::io::Write;
    use std::sync::mpsc;

    let dir = scratch("fifo");
    let fifo = dir.join("front.jpg");
    match std::process::Command::new("mkfifo").arg(&fifo).status() {
        Ok(s) if s.success() => {}
        _ => {
            eprintln!("skipped: mkfifo is not available");
            return;
        }
    }
    let mut h = app(None, &dir);
    // Should opening block on the FIFO, a writer lets it go after three
    // seconds, so the test fails instead of hanging.
    let (done, wait) = mpsc::channel::<()>();
    let writer = fifo.clone();
    std::thread::spawn(move || {
        if wait.recv_timeout(Duration::from_secs(3)) == Err(mpsc::RecvTimeoutError::Timeout)
            && let Ok(mut w) = std::fs::OpenOptions::new().write(true).open(&writer)
        {
            let _ = w.write_all(b"not a photo");
        }
    });
    let (error, opened_in) = open_until_error(&mut h, &fifo);
    let _ = done.send(());
    assert!(
        opened_in < Duration::from_millis(500),
        "opening the FIFO held the UI thread for {opened_in:?}"
    );
    let e = error.expect("no error within two seconds");
    assert!(
        e.contains(&fifo.display().to_string()) && e.contains("not a regular file"),
        "{e}"
    );
    assert!(h.state().document().photos[0].is_none());
    assert!(!h.state().photos_loading());
    // The window goes on.
    h.run_steps(3);
    assert_eq!(h.state().last_error(), Some(e.as_str()));
}

/// A PNG of `w` x `h` RGBA pixels by its header, with hardly any data.
fn png_declaring(w: u32, h: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = (crc >> 1) ^ (0xEDB8_8320 & (!(crc & 1)).wrapping_add(1));
            }
        }
        !crc
    }
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8; 4], data: &[u8]| {
        png.extend((data.len() as u32).to_be_bytes());
        let start = png.len();
        png.extend(kind);
        png.extend(data);
        let crc = crc32(&png[start..]);
        png.extend(crc.to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]); // 8 bits, RGBA, deflate, no filter, no interlace
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &[0x78, 0x9C, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]); // zlib of nothing
    chunk(b"IEND", &[]);
    png
}

#[test]
fn a_small_png_declaring_a_huge_image_is_refused_from_its_header() {
    let dir = scratch("bomb");
    let bomb = dir.join("bomb.png");
    let bytes = png_declaring(60_000, 60_000);
    assert!(bytes.len() < 100);
    std::fs::write(&bomb, &bytes).unwrap();
    let mut h = app(None, &dir);
    let start = Instant::now();
    let (error, _) = open_until_error(&mut h, &bomb);
    let e = error.expect("no error within two seconds");
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
    assert!(e.contains(&bomb.display().to_string()), "{e}");
    assert!(
        e.contains(
            "the photo is 60000 x 60000 pixels; the app opens photos of at most 100 megapixels"
        ),
        "{e}"
    );
    assert!(h.state().document().photos[0].is_none());
}

#[test]
fn a_photo_arrives_after_the_frames_that_show_it_loading_and_the_newest_wins() {
    let dir = scratch("loading");
    let person = root().join("assets/examples/person-1");
    let (first, second) = (dir.join("first.jpg"), dir.join("front.jpg"));
    std::fs::copy(person.join("profile.jpg"), &first).unwrap();
    std::fs::copy(person.join("front.jpg"), &second).unwrap();
    let mut h = app(None, &dir);
    let ctx = h.ctx.clone();
    let version = h.state().history.version;
    let start = Instant::now();
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, first.clone()));
    h.state_mut()
        .run(&ctx, Command::OpenPhoto(View::Front, second.clone()));
    // Opening read nothing on the UI thread: nothing is installed yet
    // (that waits for a frame), the view says what it loads.
    assert!(
        start.elapsed() < Duration::from_millis(200),
        "{:?}",
        start.elapsed()
    );
    assert!(h.state().document().photos[0].is_none());
    assert!(!h.state().photo_loaded(View::Front));
    assert_eq!(h.state().loading(View::Front), Some(second.as_path()));
    assert_eq!(h.state().history.version, version);
    settle(&mut h);
    assert!(h.state().photo_loaded(View::Front));
    let doc = h.state().document();
    assert_eq!(doc.photos[0].as_deref(), Some(second.as_path()));
    assert_eq!(doc.sizes[0], Some([2000, 3000]));
    // The superseded photo never came in: one undo empties the view.
    h.state_mut().run(&ctx, Command::Undo);
    assert!(h.state().document().photos[0].is_none());
    assert!(h.state().last_error().is_none(), "{:?}", h.state().messages);
}

#[test]
fn a_typed_photo_path_that_fails_to_load_brings_the_prompt_back_with_the_error() {
    let dir = scratch("typed-photo");
    let notes = dir.join("notes.jpg");
    std::fs::write(&notes, b"this is not a photo").unwrap();
    let mut h = app(None, &dir);
    let ctx = h.ctx.clone();
    h.state_mut()
        .run(&ctx, Command::Prompt(Pick::Photo(View::Front)));
    h.state_mut()
        .run(&ctx, Command::PromptAnswer(notes.clone()));
    settle(&mut h);
    let note = h.state().ui.prompt.as_ref().and_then(|p| p.note.clone());
    let note = note.expect("the prompt is back");
    assert!(
        note.contains("notes.jpg") && note.contains("not a JPEG"),
        "{note}"
    );
}
