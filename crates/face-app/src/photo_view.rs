//! One photo with its marks: zoom (wheel), pan (right or middle drag),
//! drag a point, Shift+drag / Shift+wheel to move / scale all points about
//! the pointer, click to select, to place the selected unplaced point or
//! the next anchor. Draws the wireframe and the residuals.
use std::collections::BTreeMap;
use std::path::PathBuf;

use egui::{Color32, Pos2, Rect, Sense, Shape, Stroke, Vec2, epaint::Mesh as EguiMesh};
use face_core::camera::View;
use nalgebra::Point2;

use crate::app::Command;
use crate::document::Mark;

/// A view's photo: its file and its size, where known (not the size a
/// camera's principal point implies, which a drag in the panel moves).
pub type PhotoOf = (Option<PathBuf>, Option<[u32; 2]>);

/// Zoom and pan of one photo (transient UI state).
#[derive(Clone, Debug)]
pub struct PhotoState {
    /// The photo (its file and size) they are of: another photo in the
    /// view (opened, or brought back by an undo) starts afresh, framed.
    pub of: Option<PhotoOf>,
    /// 1 = the whole image fits.
    pub zoom: f32,
    /// The image pixel shown at the middle of the view.
    pub centre: Option<Pos2>,
    /// Image pixel -> screen of the last frame: origin and scale.
    pub mapping: Option<(Pos2, f32)>,
    /// The rectangle of the last frame.
    pub rect: Rect,
    /// What a drag holds.
    drag: Option<Grab>,
}

impl Default for PhotoState {
    fn default() -> Self {
        PhotoState {
            of: None,
            zoom: 1.0,
            centre: None,
            mapping: None,
            rect: Rect::NOTHING,
            drag: None,
        }
    }
}

impl PhotoState {
    /// Starts afresh where `photo` is not the one this state is of.
    pub fn show(&mut self, photo: PhotoOf) {
        if self.of.as_ref() != Some(&photo) {
            *self = PhotoState {
                of: Some(photo),
                ..PhotoState::default()
            };
        }
    }

    /// Image pixel -> screen, as last drawn.
    pub fn to_screen(&self, p: Point2<f64>) -> Option<Pos2> {
        let (o, s) = self.mapping?;
        Some(o + Vec2::new(p.x as f32, p.y as f32) * s)
    }

    fn to_image(&self, q: Pos2) -> Option<Point2<f64>> {
        let (o, s) = self.mapping?;
        let p = (q - o) / s;
        Some(Point2::new(p.x as f64, p.y as f64))
    }
}

/// What a drag on a photo holds.
#[derive(Clone, Debug)]
enum Grab {
    /// One point, with its offset from the pointer (screen).
    Point(String, Vec2),
    /// All placed points (Shift), as they were when the drag began.
    All(Pos2, Vec<(String, Point2<f64>)>),
    /// The ear, with its offset from the pointer (screen).
    Ear(Vec2),
}

/// What the photo shows besides the marks.
pub struct Overlay<'a> {
    /// The photo's texture, if one is loaded.
    pub texture: Option<&'a egui::TextureHandle>,
    /// What is being done to this view's photo ("Loading front.jpg…"), if anything.
    pub loading: Option<&'a str>,
    /// The image size in pixels.
    pub size: [u32; 2],
    /// The wireframe, in screen coordinates of `mapping` (built by the caller).
    pub wireframe: Option<EguiMesh>,
    /// Reprojection error per feature in this view (pixels).
    pub residual_px: &'a BTreeMap<String, f64>,
    /// The marks' own deviations, pixels, where they have one.
    pub mark_sd_px: &'a BTreeMap<String, f64>,
    /// Where the adapted mesh puts each feature in this photo.
    pub node_px: &'a BTreeMap<String, Point2<f64>>,
    /// The selected feature, if it is in this view.
    pub selected: Option<&'a str>,
    /// Features the prior's robust loss distrusts (probably misplaced).
    pub suspect: &'a std::collections::BTreeSet<String>,
    /// Found points of this photo that the head leaves behind to follow
    /// the user's correction in the other photo.
    pub left_behind: &'a std::collections::BTreeSet<String>,
    /// The points the last detection placed, with how sure it was of each.
    pub found: &'a BTreeMap<String, face_detect::Found>,
    /// Write every name.
    pub names: bool,
    /// The next anchor to click, and where to find it, while the view is
    /// waiting for its anchors.
    pub anchor: Option<(&'a str, &'a str)>,
    /// The profile's ear, where its detection found one (image pixels): no
    /// feature, but fitted beside them, and dragged like one.
    pub ear: Option<Point2<f64>>,
}

/// The ear's marker.
const EAR: Color32 = Color32::from_rgb(90, 200, 235);

const PICK_RADIUS: f32 = 10.0;

/// The ring around a point that is probably misplaced.
pub const SUSPECT: Color32 = Color32::from_rgb(230, 80, 230);

/// The colour of a residual: green below 2 px, amber below 5, red above;
/// for a mark with a wider deviation of its own (`sd_px`: a found point),
/// below one and two and a half of those.
pub fn residual_colour(px: Option<f64>, sd_px: Option<f64>) -> Color32 {
    let scale = sd_px.map_or(1.0, |sd| (sd / 2.0).max(1.0));
    match px.map(|e| e / scale) {
        None => Color32::from_gray(170),
        Some(e) if e < 2.0 => Color32::from_rgb(70, 210, 90),
        Some(e) if e < 5.0 => Color32::from_rgb(240, 190, 40),
        Some(_) => Color32::from_rgb(235, 70, 60),
    }
}

/// Where the image maps for `state` in `rect`: (origin, scale).
pub fn mapping(state: &PhotoState, rect: Rect, [w, h]: [u32; 2]) -> (Pos2, f32) {
    let fit = (rect.width() / w.max(1) as f32).min(rect.height() / h.max(1) as f32);
    let scale = fit * state.zoom;
    let centre = state
        .centre
        .unwrap_or(Pos2::new(w as f32 / 2.0, h as f32 / 2.0));
    (rect.center() - centre.to_vec2() * scale, scale)
}

/// The narrower side of the box that a view frames, at least this share of
/// the wider (a frontal face's marks: 0.63 to 0.85).
const MIN_FRAMED_ASPECT: f32 = 0.6;

/// Frames the marks (the face) when the view has no pan yet: a new photo
/// opens on the face, not on the whole frame.
/// Whether it framed them.
pub fn frame_marks(
    state: &mut PhotoState,
    rect: Rect,
    size: [u32; 2],
    marks: &BTreeMap<String, Mark>,
) -> bool {
    if state.centre.is_some() || rect.width() <= 0.0 {
        return false;
    }
    let Some(bbox) = marks_box(marks) else {
        return false;
    };
    // A face is about as wide as it is tall: marks along a line (a
    // profile's midline, the eye corners alone) are framed as the face
    // around them, not as the line.
    let least = MIN_FRAMED_ASPECT * bbox.width().max(bbox.height());
    let bbox = if bbox.width().min(bbox.height()) < least {
        let size = Vec2::new(bbox.width().max(least), bbox.height().max(least));
        Rect::from_center_size(bbox.center(), size)
    } else {
        bbox
    };
    let fit = (rect.width() / size[0].max(1) as f32).min(rect.height() / size[1].max(1) as f32);
    let want = (rect.width() / (2.2 * bbox.width().max(1.0)))
        .min(rect.height() / (1.9 * bbox.height().max(1.0)));
    state.zoom = (want / fit).clamp(1.0, 40.0);
    state.centre = Some(bbox.center());
    true
}

/// The box round the placed marks (image pixels); `None` under two.
fn marks_box(marks: &BTreeMap<String, Mark>) -> Option<Rect> {
    let points: Vec<Pos2> = marks
        .values()
        .filter_map(|m| match m {
            Mark::At(p) => Some(Pos2::new(p.x as f32, p.y as f32)),
            Mark::Hidden => None,
        })
        .collect();
    (points.len() >= 2).then(|| Rect::from_points(&points))
}

/// Shows the face at one size in both views: a view just `framed` is
/// zoomed until the features both views have span as many screen pixels,
/// from top to bottom, as in the other view (the face's height is the same
/// in both photos; its width is not): in, as far as all its marks stay in
/// sight; out, no further than the whole photo. Where both were just
/// framed the smaller face is brought to the larger, then the larger to
/// where the smaller could come. A view framed before is left as it is.
/// `rect`: the views' size.
pub fn match_framing(
    states: &mut [PhotoState; 2],
    rect: Rect,
    sizes: [[u32; 2]; 2],
    marks: [&BTreeMap<String, Mark>; 2],
    framed: [bool; 2],
) {
    let at = |m: &BTreeMap<String, Mark>, name: &str| match m.get(name) {
        Some(Mark::At(p)) => Some(p.y as f32),
        _ => None,
    };
    let shared: Vec<[f32; 2]> = marks[0]
        .keys()
        .filter_map(|n| Some([at(marks[0], n)?, at(marks[1], n)?]))
        .collect();
    if shared.len() < 3 || !framed.iter().any(|f| *f) || states.iter().any(|s| s.centre.is_none()) {
        return;
    }
    let extent = |k: usize| {
        let ys = shared.iter().map(|y| y[k]);
        ys.clone().fold(f32::MIN, f32::max) - ys.fold(f32::MAX, f32::min)
    };
    let fit = |k: usize| {
        let [w, h] = sizes[k].map(|v| v.max(1) as f32);
        (rect.width() / w).min(rect.height() / h)
    };
    // Screen pixels from the shared features' top to bottom at zoom 1.
    let unit: [f32; 2] = std::array::from_fn(|k| extent(k) * fit(k));
    if unit.iter().any(|h| h.is_nan() || *h <= 0.0) {
        return;
    }
    // The most zoom at which all of a view's marks stay in sight, with a
    // margin.
    let most = |k: usize| {
        marks_box(marks[k]).map_or(1.0, |b| {
            let z = (rect.width() / (1.15 * b.width().max(1.0)))
                .min(rect.height() / (1.15 * b.height().max(1.0)))
                / fit(k);
            z.clamp(1.0, 40.0)
        })
    };
    let screen = |states: &[PhotoState; 2], k: usize| unit[k] * states[k].zoom;
    let set = |states: &mut [PhotoState; 2], k: usize, target: f32| {
        let z = target / unit[k];
        states[k].zoom = z.min(most(k).max(states[k].zoom)).max(1.0);
    };
    if framed == [true, true] {
        let larger = (screen(states, 0) < screen(states, 1)) as usize;
        set(states, 1 - larger, screen(states, larger));
        set(states, larger, screen(states, 1 - larger));
    } else {
        let k = framed[1] as usize;
        set(states, k, screen(states, 1 - k));
    }
}

/// Shows one photo; returns what the user asked for.
pub fn photo_ui(
    ui: &mut egui::Ui,
    view: View,
    marks: &BTreeMap<String, Mark>,
    overlay: Overlay<'_>,
    state: &mut PhotoState,
) -> Vec<Command> {
    let mut out = Vec::new();
    let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
    let rect = response.rect;
    state.rect = rect;
    let [w, h] = overlay.size;
    let (origin, scale) = mapping(state, rect, overlay.size);
    state.mapping = Some((origin, scale));

    let placed: Vec<(&String, Pos2)> = marks
        .iter()
        .filter_map(|(n, m)| match m {
            Mark::At(p) => Some((n, state.to_screen(*p)?)),
            Mark::Hidden => None,
        })
        .collect();
    let in_image: Vec<(String, Point2<f64>)> = marks
        .iter()
        .filter_map(|(n, m)| match m {
            Mark::At(p) => Some((n.clone(), *p)),
            Mark::Hidden => None,
        })
        .collect();
    let shift = ui.input(|i| i.modifiers.shift);

    // Wheel: zoom about the pointer; with Shift, scale the points about it.
    if response.hovered() {
        let (delta, pointer) = ui.input(|i| (i.smooth_scroll_delta, i.pointer.hover_pos()));
        let scroll = if delta.y != 0.0 { delta.y } else { delta.x };
        if scroll != 0.0
            && let Some(q) = pointer
            && let Some(p) = state.to_image(q)
        {
            if shift {
                // Fine: a wheel notch scales the points by about 2%.
                let factor = (scroll * 0.0005).exp();
                let marks = in_image
                    .iter()
                    .map(|(n, m)| (n.clone(), p + (m - p) * factor as f64))
                    .collect();
                out.push(Command::MoveMarks {
                    view,
                    marks,
                    scaling: true,
                });
            } else {
                let zoom = (state.zoom * (scroll * 0.003).exp()).clamp(0.2, 40.0);
                let new_scale = scale / state.zoom * zoom;
                let centre = Pos2::new(p.x as f32, p.y as f32) - (q - rect.center()) / new_scale;
                state.zoom = zoom;
                state.centre = Some(centre);
            }
        }
    }
    let nearest = |q: Pos2| {
        placed
            .iter()
            .map(|(n, p)| (*n, *p, p.distance(q)))
            .filter(|(_, _, d)| *d <= PICK_RADIUS)
            .min_by(|a, b| a.2.total_cmp(&b.2))
    };
    let pointer = response.interact_pointer_pos().or(response.hover_pos());
    let ear = overlay.ear.and_then(|e| state.to_screen(e));

    let pressed_at = ui.input(|i| i.pointer.press_origin()).or(pointer);
    if response.drag_started_by(egui::PointerButton::Primary)
        && let Some(q) = pressed_at
    {
        if shift {
            state.drag = Some(Grab::All(q, in_image.clone()));
        } else if let Some((name, p, _)) = nearest(q) {
            state.drag = Some(Grab::Point(name.clone(), p - q));
            out.push(Command::Select(Some((view, name.clone()))));
        } else if let Some(e) = ear.filter(|e| e.distance(q) <= PICK_RADIUS) {
            state.drag = Some(Grab::Ear(e - q));
        }
    }
    if response.dragged() {
        let primary = response.dragged_by(egui::PointerButton::Primary);
        match (&state.drag, pointer) {
            (Some(Grab::Point(name, offset)), Some(q)) if primary => {
                if let Some(to) = state.to_image(q + *offset) {
                    out.push(Command::DragTo {
                        view,
                        name: name.clone(),
                        to,
                    });
                }
            }
            (Some(Grab::Ear(offset)), Some(q)) if primary => {
                if let Some(to) = state.to_image(q + *offset) {
                    out.push(Command::DragEar { view, to });
                }
            }
            (Some(Grab::All(from, start)), Some(q)) if primary => {
                let d = (q - *from) / scale;
                let d = nalgebra::Vector2::new(d.x as f64, d.y as f64);
                let marks = start.iter().map(|(n, p)| (n.clone(), p + d)).collect();
                out.push(Command::MoveMarks {
                    view,
                    marks,
                    scaling: false,
                });
            }
            _ if !primary => {
                let d = response.drag_delta() / scale;
                let c = state
                    .centre
                    .unwrap_or(Pos2::new(w as f32 / 2.0, h as f32 / 2.0));
                state.centre = Some(c - d);
            }
            // A left drag that misses the points does nothing.
            _ => {}
        }
    }
    if response.drag_stopped() && state.drag.take().is_some() {
        out.push(Command::EndDrag);
    }
    if response.clicked()
        && let Some(q) = pointer
    {
        match nearest(q) {
            Some((name, _, _)) => out.push(Command::Select(Some((view, name.clone())))),
            None if overlay.anchor.is_some() && overlay.texture.is_some() => {
                if let Some(to) = state.to_image(q) {
                    out.push(Command::Anchor { view, to });
                }
            }
            None => match overlay.selected {
                Some(name) if !matches!(marks.get(name), Some(Mark::At(_))) => {
                    if let Some(to) = state.to_image(q) {
                        out.push(Command::Place {
                            view,
                            name: name.to_string(),
                            to,
                        });
                    }
                }
                _ => out.push(Command::Select(None)),
            },
        }
    }
    if response.double_clicked() {
        state.zoom = 1.0;
        state.centre = None;
    }

    // Drawing.
    let painter = painter.with_clip_rect(rect);
    painter.rect_filled(rect, 0.0, Color32::from_gray(24));
    let image_rect = Rect::from_min_size(origin, Vec2::new(w as f32, h as f32) * scale);
    match overlay.texture {
        Some(t) => {
            let uv = Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0));
            painter.image(t.id(), image_rect, uv, Color32::WHITE);
        }
        None => {
            painter.rect_filled(image_rect, 0.0, Color32::from_gray(48));
        }
    }
    if let Some(mesh) = overlay.wireframe {
        // Only over the photo: the head may reach past its edges.
        painter
            .with_clip_rect(image_rect.intersect(rect))
            .add(Shape::mesh(mesh));
    }
    let hovered = response
        .hover_pos()
        .and_then(nearest)
        .map(|(n, _, _)| n.clone());
    // The selected and hovered point's labels placed first: other labels
    // that would cover a placed one are left out.
    let mut drawn: Vec<Rect> = Vec::new();
    let mut labels = Vec::new();
    let mut order: Vec<&(&String, Pos2)> = placed.iter().collect();
    order.sort_by_key(|(n, _)| {
        !(overlay.selected == Some(n.as_str()) || hovered.as_deref() == Some(n.as_str()))
    });
    for (name, p) in order {
        let residual = overlay.residual_px.get(*name).copied();
        let selected = overlay.selected == Some(name.as_str());
        let suspect = overlay.suspect.contains(*name);
        if overlay.names || selected || hovered.as_deref() == Some(name.as_str()) {
            let text = match residual {
                Some(e) => format!("{name}  {e:.1} px"),
                None => name.to_string(),
            };
            // What is said of the point on a second line: a narrow label
            // hides fewer of its neighbours.
            let text = match found_here(overlay.found, marks, name) {
                _ if suspect => format!("{text}\nprobably misplaced"),
                _ if overlay.left_behind.contains(*name) => {
                    format!("{text}\nleft behind: the head follows your point in the other photo")
                }
                Some(f) => format!(
                    "{text}\nfound, {:.0} % sure, ±{:.0} px",
                    100.0 * f.confidence,
                    f.expected_error_px
                ),
                None => text,
            };
            let galley =
                painter.layout_no_wrap(text, egui::FontId::proportional(13.0), Color32::WHITE);
            let others: Vec<Pos2> = placed
                .iter()
                .filter(|(n, _)| n != name)
                .map(|(_, q)| *q)
                .collect();
            // The selected and hovered point's label goes anywhere around it;
            // the names, above their points, where each is plainly whose.
            let on_top = selected || hovered.as_deref() == Some(name.as_str());
            let places = if on_top { 8 } else { 2 };
            let Some(at) = label_place(*p, galley.size(), rect, &others, &drawn, places) else {
                continue;
            };
            drawn.push(Rect::from_min_size(at, galley.size()).expand(3.0));
            labels.push((on_top, at, galley));
        }
    }
    // The names beneath the markers, which stay in sight to be dragged; the
    // selected and hovered point's label over them, placed to hide few.
    for (_, at, galley) in labels.iter().filter(|(top, _, _)| !top) {
        label(&painter, *at, galley.clone());
    }
    for (name, p) in &placed {
        let residual = overlay.residual_px.get(*name).copied();
        let colour = residual_colour(residual, overlay.mark_sd_px.get(*name).copied());
        if let Some(node) = overlay.node_px.get(*name).and_then(|n| state.to_screen(*n)) {
            painter.line_segment([*p, node], Stroke::new(1.5, colour));
        }
        let selected = overlay.selected == Some(name.as_str());
        if selected {
            painter.circle_stroke(*p, 9.0, Stroke::new(2.0, Color32::WHITE));
        }
        if overlay.suspect.contains(*name) || overlay.left_behind.contains(*name) {
            painter.circle_stroke(*p, 7.0, Stroke::new(2.0, SUSPECT));
        } else if let Some(f) = found_here(overlay.found, marks, name) {
            painter.circle_stroke(*p, 7.0, Stroke::new(1.5, confidence_colour(f.confidence)));
        }
        painter.circle(*p, 4.5, colour, Stroke::new(1.0, Color32::BLACK));
    }
    if let Some(e) = ear {
        let d = 6.0;
        let corners = [
            Vec2::new(0.0, -d),
            Vec2::new(d, 0.0),
            Vec2::new(0.0, d),
            Vec2::new(-d, 0.0),
        ];
        let outline: Vec<Pos2> = corners.iter().map(|c| e + *c).collect();
        painter.add(Shape::closed_line(outline, Stroke::new(2.0, EAR)));
        let near = response
            .hover_pos()
            .is_some_and(|q| q.distance(e) <= PICK_RADIUS);
        if near || matches!(state.drag, Some(Grab::Ear(_))) {
            let text = "ear, found\nit tells how far round the side the photo was taken";
            let galley = painter.layout_no_wrap(
                text.into(),
                egui::FontId::proportional(13.0),
                Color32::WHITE,
            );
            let others: Vec<Pos2> = placed.iter().map(|(_, q)| *q).collect();
            if let Some(at) = label_place(e, galley.size(), rect, &others, &drawn, 8) {
                labels.push((true, at, galley));
            }
        }
    }
    for (_, at, galley) in labels.into_iter().filter(|(top, _, _)| *top) {
        label(&painter, at, galley);
    }
    let font = egui::FontId::proportional(14.0);
    let title = painter.layout_no_wrap(view.to_string(), font.clone(), Color32::WHITE);
    label(&painter, rect.left_top() + Vec2::new(8.0, 6.0), title);
    // What to do, over the marks.
    let say = match (overlay.loading, overlay.texture, overlay.anchor) {
        (Some(doing), _, _) => Some(doing.to_string()),
        (None, None, _) => Some(format!(
            "Drop a {view} photo here\nor use File > Open {view} photo…"
        )),
        (None, Some(_), Some((_, how))) => Some(format!("Click {how}")),
        _ => None,
    };
    if let Some(text) = say {
        let galley = painter.layout(text, font, Color32::WHITE, rect.width() - 24.0);
        let anchors = overlay.loading.is_none() && overlay.texture.is_some();
        let at = match overlay.anchor.filter(|_| anchors) {
            // Anchors: at the bottom, so the face stays in sight.
            Some(_) => Pos2::new(
                rect.center().x - galley.size().x / 2.0,
                rect.bottom() - 12.0 - galley.size().y,
            ),
            None => rect.center() - galley.size() / 2.0,
        };
        let size = galley.size();
        label(&painter, at, galley);
        if overlay.loading.is_some() {
            let time = ui.input(|i| i.time);
            busy(&painter, at + Vec2::new(size.x / 2.0, -20.0), time);
        }
    }
    out
}

/// A turning arc: something is being done. It turns with the frames the
/// load's polling asks for (ten a second), not by asking for every frame
/// as egui's spinner does: on a software renderer that starves the load.
fn busy(painter: &egui::Painter, centre: Pos2, time: f64) {
    let start = (time * 5.0 % std::f64::consts::TAU) as f32;
    let arc = (0..=12)
        .map(|i| centre + 9.0 * Vec2::angled(start + i as f32 * 0.35))
        .collect();
    painter.add(Shape::line(arc, Stroke::new(2.5, Color32::WHITE)));
}

/// How sure the detection was of `name`, while it is where the detection
/// put it.
fn found_here<'a>(
    found: &'a BTreeMap<String, face_detect::Found>,
    marks: &BTreeMap<String, Mark>,
    name: &str,
) -> Option<&'a face_detect::Found> {
    let f = found.get(name)?;
    matches!(marks.get(name), Some(Mark::At(p)) if *p == f.at).then_some(f)
}

/// The ring of a point found automatically: cyan when the detection is
/// sure of it (a measured 95th-percentile error of `SURE_P95` or less on a
/// face the network is sure of), through yellow to orange as it is not (at
/// [`face_detect::features::MAX_P95`], beyond which no point is placed).
/// Spread evenly over that span of errors, the colours tell the frontal
/// photo's surest points (the eye and nose, 3 to 4 %) from its least sure
/// (the jaw's angle, 10 %) and those from the profile's laid-out ones.
pub fn confidence_colour(confidence: f64) -> Color32 {
    let (orange, yellow, cyan) = (
        [255.0, 120.0, 30.0],
        [240.0, 220.0, 40.0],
        [60.0, 220.0, 255.0],
    );
    let of = |p95: f64| face_detect::features::confidence(1.0, p95).ln();
    let (sure, unsure) = (of(SURE_P95), of(face_detect::features::MAX_P95));
    let t = ((confidence.max(1e-12).ln() - unsure) / (sure - unsure)).clamp(0.0, 1.0) as f32 * 2.0;
    let (a, b, t) = if t < 1.0 {
        (orange, yellow, t)
    } else {
        (yellow, cyan, t - 1.0)
    };
    let c = |i: usize| (a[i] + (b[i] - a[i]) * t) as u8;
    Color32::from_rgb(c(0), c(1), c(2))
}

/// A found point whose measured 95th-percentile error is this (eye spans)
/// or less is ringed cyan: about the frontal photo's surest.
const SURE_P95: f64 = 0.03;

/// Where a label of `size` for the point at `p` goes: beside it, inside
/// `view`, clear of the labels already `drawn`, and over as few of the
/// `others` points' markers as it can (a long label beside an eye corner
/// would hide the eye's other points), among the first `places` of eight
/// around it. `None` where every place meets a drawn label.
fn label_place(
    p: Pos2,
    size: Vec2,
    view: Rect,
    others: &[Pos2],
    drawn: &[Rect],
    places: usize,
) -> Option<Pos2> {
    let (gap, half) = (8.0, size / 2.0);
    // Up-right first, as before; then the other corners, then the sides.
    let candidates = [
        Vec2::new(gap, -gap - size.y),
        Vec2::new(-gap - size.x, -gap - size.y),
        Vec2::new(gap, gap),
        Vec2::new(-gap - size.x, gap),
        Vec2::new(gap + 4.0, -half.y),
        Vec2::new(-gap - 4.0 - size.x, -half.y),
        Vec2::new(-half.x, -2.0 * gap - size.y),
        Vec2::new(-half.x, 2.0 * gap),
    ];
    let inside = view.shrink(2.0);
    candidates[..places.min(candidates.len())]
        .iter()
        .map(|d| p + *d)
        .filter(|at| inside.contains_rect(Rect::from_min_size(*at, size)))
        .filter_map(|at| {
            let bounds = Rect::from_min_size(at, size).expand(3.0);
            if drawn.iter().any(|r| r.intersects(bounds)) {
                return None;
            }
            // A marker is 4.5 px across its centre, plus its ring.
            let covered = others
                .iter()
                .filter(|q| bounds.expand(7.0).contains(**q))
                .count();
            Some((covered, at))
        })
        .min_by_key(|(covered, _)| *covered)
        .map(|(_, at)| at)
        .or_else(|| {
            // Too near the view's edges for any place beside the point:
            // up-right, pushed inside, as long as it meets no label.
            let at = p + candidates[0];
            let at = Pos2::new(
                at.x.min(inside.right() - size.x).max(inside.left()),
                at.y.max(inside.top()),
            );
            let bounds = Rect::from_min_size(at, size).expand(3.0);
            (!drawn.iter().any(|r| r.intersects(bounds))).then_some(at)
        })
}

/// Text on a dark box, readable over any photo.
fn label(painter: &egui::Painter, at: Pos2, galley: std::sync::Arc<egui::Galley>) {
    painter.rect_filled(
        Rect::from_min_size(at, galley.size()).expand(3.0),
        3.0,
        Color32::from_black_alpha(180),
    );
    painter.galley(at, galley, Color32::WHITE);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rings_span_cyan_to_orange_over_the_measured_errors() {
        let ring = |p95: f64| confidence_colour(face_detect::features::confidence(1.0, p95));
        assert_eq!(ring(0.03), Color32::from_rgb(60, 220, 255));
        assert_eq!(ring(0.02), ring(0.03));
        assert_eq!(
            ring(face_detect::features::MAX_P95),
            Color32::from_rgb(255, 120, 30)
        );
        // Halfway, yellow; the frontal photo's surest and least sure
        // points (4 and 10 %) apart by more than a shade.
        assert_eq!(ring(0.09), Color32::from_rgb(240, 220, 40));
        let (a, b) = (ring(0.04), ring(0.10));
        let apart: i32 = (0..3)
            .map(|i| (i32::from(a[i]) - i32::from(b[i])).abs())
            .sum();
        assert!(apart > 150, "{a:?} against {b:?}");
        // A face the network is less sure of rings its points less surely.
        assert_ne!(
            confidence_colour(0.5 * face_detect::features::confidence(1.0, 0.03)),
            ring(0.03)
        );
    }

    fn framed(points: &[[f64; 2]]) -> (PhotoState, Rect) {
        let marks = points
            .iter()
            .enumerate()
            .map(|(i, p)| (format!("m{i}"), Mark::At(Point2::new(p[0], p[1]))))
            .collect();
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 700.0));
        let mut state = PhotoState::default();
        frame_marks(&mut state, rect, [2000, 3000], &marks);
        (state, rect)
    }

    /// Image pixels across the view once framed.
    fn shown_width(state: &PhotoState, rect: Rect) -> f32 {
        rect.width() / mapping(state, rect, [2000, 3000]).1
    }

    #[test]
    fn marks_along_a_line_are_framed_as_a_face_not_as_the_line() {
        // A profile's midline: nasion, nose tip, subnasale, chin.
        let (state, rect) = framed(&[
            [1000.0, 1000.0],
            [1040.0, 1150.0],
            [1010.0, 1200.0],
            [1005.0, 1400.0],
        ]);
        assert!(shown_width(&state, rect) >= 400.0, "{state:?}");
        assert!(state.zoom < 10.0, "{state:?}");
    }

    #[test]
    fn a_face_shaped_box_is_framed_by_its_width() {
        let (state, rect) = framed(&[[800.0, 1000.0], [1140.0, 1000.0], [970.0, 1540.0]]);
        assert!(
            (shown_width(&state, rect) - 2.2 * 340.0).abs() < 1.0,
            "{state:?}"
        );
    }

    #[test]
    fn both_views_show_the_face_at_one_height() {
        let marks = |points: &[(&str, [f64; 2])]| -> BTreeMap<String, Mark> {
            points
                .iter()
                .map(|(n, p)| (n.to_string(), Mark::At(Point2::new(p[0], p[1]))))
                .collect()
        };
        // The frontal face 600 px tall; the profile's 700 px, with the back
        // of the head far behind it.
        let front = marks(&[
            ("brow", [800.0, 1000.0]),
            ("eye", [1140.0, 1100.0]),
            ("nose", [970.0, 1300.0]),
            ("chin", [970.0, 1600.0]),
        ]);
        let profile = marks(&[
            ("brow", [1500.0, 900.0]),
            ("nose", [1650.0, 1400.0]),
            ("chin", [1500.0, 1600.0]),
            ("back", [800.0, 1200.0]),
        ]);
        let rect = Rect::from_min_size(Pos2::ZERO, Vec2::new(300.0, 700.0));
        let sizes = [[2000, 3000], [3000, 4000]];
        let mut states = [PhotoState::default(), PhotoState::default()];
        let framed =
            [0, 1].map(|k| frame_marks(&mut states[k], rect, sizes[k], [&front, &profile][k]));
        assert_eq!(framed, [true, true]);
        let own = states.clone().map(|s| s.zoom);
        match_framing(&mut states, rect, sizes, [&front, &profile], framed);
        let height = |k: usize, extent: f32| extent * mapping(&states[k], rect, sizes[k]).1;
        let (f, p) = (height(0, 600.0), height(1, 700.0));
        assert!((f - p).abs() < 0.5, "front {f} px, profile {p} px");
        // The profile's face came up as far as its marks stay in sight (the
        // back of the head near the view's edge), the front's down to it.
        assert!(
            states[1].zoom > own[1] && states[0].zoom < own[0],
            "{own:?} {states:?}"
        );
        for (k, m) in [&front, &profile].into_iter().enumerate() {
            let (origin, scale) = mapping(&states[k], rect, sizes[k]);
            for mark in m.values() {
                let Mark::At(q) = mark else { continue };
                let on = origin + Vec2::new(q.x as f32, q.y as f32) * scale;
                assert!(rect.contains(on), "view {k}: {on:?} out of sight");
            }
        }
        // A view the user framed long ago is left as it is.
        let mut again = [states[0].clone(), PhotoState::default()];
        again[0].zoom *= 0.8;
        let kept = again[0].zoom;
        let framed = [false, frame_marks(&mut again[1], rect, sizes[1], &profile)];
        match_framing(&mut again, rect, sizes, [&front, &profile], framed);
        assert_eq!(again[0].zoom, kept);
        let (f, p) = (
            600.0 * mapping(&again[0], rect, sizes[0]).1,
            700.0 * mapping(&again[1], rect, sizes[1]).1,
        );
        assert!((f - p).abs() < 0.5, "front {f} px, profile {p} px");
    }

    #[test]
    fn a_label_goes_where_it_hides_no_other_point() {
        let view = Rect::from_min_size(Pos2::ZERO, Vec2::new(600.0, 400.0));
        let size = Vec2::new(220.0, 16.0);
        let p = Pos2::new(300.0, 200.0);
        let bounds = |at: Pos2| Rect::from_min_size(at, size).expand(10.0);
        // Nothing near: up and to the right, as ever.
        let at = label_place(p, size, view, &[], &[], 8).unwrap();
        assert!(at.x > p.x && at.y < p.y, "{at:?}");
        // An eye's other corner up-right and its lid up-left: below.
        let eye = [Pos2::new(360.0, 185.0), Pos2::new(250.0, 180.0)];
        let at = label_place(p, size, view, &eye, &[], 8).unwrap();
        assert!(eye.iter().all(|q| !bounds(at).contains(*q)), "{at:?}");
        // At the view's right edge it stays inside.
        let edge = Pos2::new(590.0, 200.0);
        let at = label_place(edge, size, view, &[], &[], 8).unwrap();
        assert!(view.contains_rect(Rect::from_min_size(at, size)), "{at:?}");
        // Every place beside the point taken by drawn labels: none.
        let all = [Rect::from_center_size(p, Vec2::new(800.0, 120.0))];
        assert_eq!(label_place(p, size, view, &[], &all, 8), None);
    }

    #[test]
    fn a_found_point_is_graded_by_its_own_deviation() {
        let [green, amber, red] = [0.5, 3.0, 8.0].map(|e| residual_colour(Some(e), None));
        assert!(green != amber && amber != red && green != red);
        // 8 px off a point found to within 10 px: within its deviation.
        assert_eq!(residual_colour(Some(8.0), Some(10.0)), green);
        assert_eq!(residual_colour(Some(20.0), Some(10.0)), amber);
        assert_eq!(residual_colour(Some(30.0), Some(10.0)), red);
        // A deviation below 2 px grades as a mark does.
        assert_eq!(residual_colour(Some(3.0), Some(0.5)), amber);
    }
}
