//! The profile photo's points: the frontal networks fail on a true profile,
//! so the head is laid out from the person's silhouette instead. The nose
//! tip (the front edge's most forward point) and the chin (where the front
//! edge turns back to the neck) anchor the generic head's profile layout;
//! the midline points then move to the front edge's bumps and hollows
//! nearest to where the layout put them.
use std::collections::BTreeMap;

use face_core::adapt::VertexMark;
use face_core::camera::{ProfileSide, View};
use face_core::initial_marks::{Photo, laid_out_with};
use face_core::model::Model;
use nalgebra::{Point2, Point3, Vector2};

use crate::ear::{Ear, find_ear};
use crate::features::{self, Found, confidence, mapping};
use crate::sampling::Pyramid;
use crate::silhouette::Silhouette;

/// The profile is outlined on a copy at least this many rows tall.
const WORK_ROWS: u32 = 800;

/// Why the profile's points could not be found.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// No person stands out from the background.
    #[error(
        "no head found against the background of the profile photo (the person should stand out from a plain or smooth background)"
    )]
    NoHead,
    /// Other things stand out of the background beside the person.
    #[error(
        "the profile photo's background is not plain: things beside the person stand out of it ({share:.0} % of the person's area), so the head's outline cannot be told from them; take the side photo against a plain wall, or mark the profile's points yourself"
    )]
    Cluttered {
        /// What stands out beside the person, % of the person's area.
        share: f64,
    },
    /// The outline has no nose.
    #[error("the profile's outline shows no nose: is it a side view?")]
    NoNose,
    /// The face reaches the photo's border.
    #[error("the face is cut by the profile photo's border: the whole head should be in the photo")]
    Cut,
    /// The photo shows a face from the front.
    #[error(
        "the side photo shows the face from the front, turned only about {turn_deg:.0} degrees, not from the side: give a photo taken from the side, about 90 degrees round, or mark its points yourself"
    )]
    Frontal {
        /// The landmark network's face presence, 0..1.
        presence: f64,
        /// The face's turn from the camera that its landmarks give, degrees.
        turn_deg: f64,
    },
    /// The networks could not run.
    #[error(transparent)]
    Network(#[from] crate::network::NetworkError),
    /// The generic head could not be laid out.
    #[error("the head could not be laid out on the profile's outline")]
    Layout,
}

/// What was found in a profile photo.
#[derive(Clone, Debug)]
pub struct ProfilePoints {
    /// The side the photo shows.
    pub side: ProfileSide,
    /// The points, by feature.
    pub points: BTreeMap<String, Found>,
    /// The features placed on the outline (the rest are laid out).
    pub on_outline: Vec<String>,
    /// The ear's centre (photo pixels) and its contrast, where one was
    /// searched for.
    pub ear: Option<Ear>,
    /// The ear tied to the shipped head's vertex (`mapping.json`'s `ear`),
    /// with its measured per-axis deviation in pixels, where it turned the
    /// layout: it stood out of the head's side ([`MIN_EAR_CONTRAST`]) and
    /// the head is the shipped one. The camera estimate and the identity
    /// prior fit it beside the points, as the frontal landmarks.
    pub landmarks: Vec<VertexMark>,
    /// The eye span in the photo's pixels that the outline's head depth
    /// gives (through the generic head's proportions): the unit of the
    /// measured errors and offsets.
    pub eye_span_px: f64,
}

/// An ear shaded this much more than the head's side around it
/// ([`Ear::contrast`]) is taken for one: twice the median of the boxes
/// searched. Below it (hair over the ear, a blurred or flat-lit photo) the
/// profile is laid out from the nose tip and chin alone.
pub const MIN_EAR_CONTRAST: f64 = 2.0;

/// More of the photo than this share of the person's area standing out of
/// the background beside them ([`Silhouette::stray`]) is a room's things,
/// not a plain background: the outline found among them is not the head's
/// (on rendered people in front of coloured blocks, 30 to 97 %, and the
/// points were off by one to four eye spans; against a smooth background,
/// none). A picture frame or a light switch on the wall stays below it.
pub const MAX_STRAY: f64 = 0.2;

/// The profile points of `model`'s generic head `head` in `pyramid`'s
/// photo, taken with a lens of `focal_px`; `side` if known, else the side
/// the outline's nose points to. Where `model` is the shipped head (its
/// vertices are those the measured ear is tied to), the ear found turns
/// the layout to how far round the side the photo was taken.
pub fn profile_points(
    pyramid: &Pyramid,
    model: &Model,
    head: &[Point3<f64>],
    focal_px: f64,
    side: Option<ProfileSide>,
    shipped: bool,
) -> Result<ProfilePoints, ProfileError> {
    let (img, scale) = pyramid.at_least(WORK_ROWS);
    let shape = Silhouette::of(img);
    if shape.area() < shape.width * shape.height / 50 {
        return Err(ProfileError::NoHead);
    }
    if shape.stray > MAX_STRAY {
        return Err(ProfileError::Cluttered {
            share: 100.0 * shape.stray,
        });
    }
    let top = shape.top().ok_or(ProfileError::NoHead)?;
    let depth = head_depth(&shape, top);
    let ratios = Ratios::of(model, head).ok_or(ProfileError::Layout)?;
    let outline = |side: ProfileSide| Outline::new(&shape, side, top, depth, &ratios);
    let chosen = match side {
        Some(s) => outline(s),
        None => {
            let (r, l) = (outline(ProfileSide::Right), outline(ProfileSide::Left));
            match (r, l) {
                (Some(r), Some(l)) => Some(if r.peak >= l.peak { r } else { l }),
                (r, l) => r.or(l),
            }
        }
    };
    // A face at the photo's side border has lost its nose, or may have.
    let width = shape.width as f64;
    let head_rows = top..(top + depth as usize).min(shape.height);
    let touches = |forward: bool| {
        let edge = shape.edge(forward);
        head_rows
            .clone()
            .any(|y| edge[y].is_some_and(|x| x <= 0.0 || x >= width))
    };
    let cut = |s: ProfileSide| touches(s == ProfileSide::Right);
    let outline = match chosen {
        Some(o) if !cut(o.side) => o,
        Some(_) => return Err(ProfileError::Cut),
        None if touches(true) || touches(false) => return Err(ProfileError::Cut),
        None => return Err(ProfileError::NoNose),
    };
    let photo_px = |p: Point2<f64>| p / scale;
    let forward = match outline.side {
        ProfileSide::Right => 1.0,
        ProfileSide::Left => -1.0,
    };
    let ear = find_ear(img, &shape, outline.point(outline.nose), forward, depth).map(|e| Ear {
        at: photo_px(e.at),
        ..e
    });
    let anchors = vec![
        (
            "nose_tip".to_string(),
            photo_px(outline.point(outline.nose)),
        ),
        ("chin".to_string(), photo_px(outline.point(outline.chin))),
    ];
    let photo = Photo {
        view: View::Profile,
        size: pyramid.size(),
        focal_px,
        side: outline.side,
    };
    // The ear found, its vertex and that tie's measured median error.
    let tie = mapping().ear.as_ref().map(|t| match outline.side {
        ProfileSide::Right => (t.right, t.median),
        ProfileSide::Left => (t.left, t.median),
    });
    let tied = ear
        .filter(|e| shipped && e.contrast >= MIN_EAR_CONTRAST)
        .zip(tie.filter(|&(v, _)| (v as usize) < head.len()));
    let also: Vec<(Point3<f64>, Point2<f64>)> = tied
        .iter()
        .map(|(e, (v, _))| (head[*v as usize], e.at))
        .collect();
    let laid = laid_out_with(model, head, &photo, &anchors, &also).ok_or(ProfileError::Layout)?;
    // Where the generic head's proportions put a feature's row, from the
    // nose tip's and the chin's.
    let (nose_row, chin_row) = (outline.nose as f64, outline.chin as f64);
    let laid_row = |n: &str| {
        let at =
            |n: &str| Some(head[model.features.iter().find(|f| f.name == n)?.vertex as usize].y);
        let (y, nose, chin) = (at(n)?, at("nose_tip")?, at("chin")?);
        (nose > chin).then(|| nose_row - (y - nose) / (nose - chin) * (chin_row - nose_row))
    };
    let midline = outline.midline(depth, [laid_row("glabella"), laid_row("nasion")]);
    let mut on_outline = Vec::new();
    let mut points = BTreeMap::new();
    // The midline points are on the outline whether or not the generic
    // head's surface faces the camera there.
    let mut all = laid;
    for (name, y) in &midline {
        if !all.iter().any(|(n, _)| n == name) {
            all.push((name.to_string(), photo_px(outline.point(*y))));
        }
    }
    let span = ratios.eye_span_per_depth * depth / scale;
    for (name, at) in all {
        let snapped = midline
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, y)| photo_px(outline.point(*y)));
        if snapped.is_some() {
            on_outline.push(name.clone());
        }
        let measured = mapping().profile.iter().find(|f| f.name == name);
        let (median, p95, offset) =
            measured.map_or((0.05, 0.1, [0.0; 2]), |f| (f.median, f.p95, f.offset));
        // Where the outline places the feature, its measured offset from
        // there (the outline's extremes and hollows are not quite the
        // vocabulary's points); the layout's points stand as laid out.
        let at = snapped.map_or(at, |p| {
            p + Vector2::new(forward * offset[0], offset[1]) * span
        });
        points.insert(
            name,
            Found {
                at,
                expected_error_px: median * span,
                confidence: confidence(1.0, p95),
            },
        );
    }
    Ok(ProfilePoints {
        side: outline.side,
        points,
        on_outline,
        ear,
        landmarks: tied
            .iter()
            .map(|(e, (vertex, median))| features::tied(*vertex, e.at, *median, span))
            .collect(),
        eye_span_px: span,
    })
}

/// The head's front-to-back depth in the photo (pixels): the widest row
/// above the chin, scanning down from the top while the rows scanned are
/// fewer than 0.8 of the widest so far.
fn head_depth(shape: &Silhouette, top: usize) -> f64 {
    let (fwd, back) = (shape.edge(true), shape.edge(false));
    let mut widest = 0f64;
    for y in top..shape.height {
        if let (Some(f), Some(b)) = (fwd[y], back[y]) {
            widest = widest.max(f - b);
        }
        if (y - top) as f64 > 0.8 * widest && widest > 0.0 {
            break;
        }
    }
    widest
}

/// The generic head's proportions in profile, in head depths (the nose tip
/// to the back of the head): how far below the top the nose tip is, how far
/// below that the chin, and the eye span.
struct Ratios {
    nose_below_top: f64,
    chin_below_nose: f64,
    eye_span_per_depth: f64,
}

impl Ratios {
    fn of(model: &Model, head: &[Point3<f64>]) -> Option<Ratios> {
        let at = |n: &str| Some(head[model.features.iter().find(|f| f.name == n)?.vertex as usize]);
        let (top, nose, chin, back) = (
            at("head_top")?,
            at("nose_tip")?,
            at("chin")?,
            at("head_back")?,
        );
        let depth = nose.z - back.z;
        let eyes = (at("eye_l_outer")? - at("eye_r_outer")?).norm();
        (depth > 0.0).then(|| Ratios {
            nose_below_top: (top.y - nose.y) / depth,
            chin_below_nose: (nose.y - chin.y) / depth,
            eye_span_per_depth: eyes / depth,
        })
    }
}

/// How far each of `rows` stands out of the least-squares line through
/// `forward` over them.
fn above_line(rows: &[usize], forward: &[f64]) -> Vec<f64> {
    let n = rows.len().max(1) as f64;
    let my = rows.iter().map(|&y| y as f64).sum::<f64>() / n;
    let mf = rows.iter().map(|&y| forward[y]).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &y in rows {
        sxy += (y as f64 - my) * (forward[y] - mf);
        sxx += (y as f64 - my).powi(2);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    rows.iter()
        .map(|&y| forward[y] - (mf + slope * (y as f64 - my)))
        .collect()
}

/// The front edge of a profile photo's silhouette, row by row.
struct Outline {
    side: ProfileSide,
    /// The edge's column on each row (work pixels).
    edge: Vec<Option<f64>>,
    /// Forwardness on each row: the edge's column, negated when the face
    /// looks to the image's left.
    forward: Vec<f64>,
    nose: usize,
    chin: usize,
    /// How far the edge falls back from the nose tip both above it (up the
    /// bridge, 0.15 head depths) and below (to the subnasale, 0.1), the
    /// lesser (pixels): a step, such as hair's lower edge at the back of the
    /// head, falls back on one side only.
    peak: f64,
}

/// Degrees below the face's forward direction of the tangent that finds
/// the chin feature on the outline.
const CHIN_TANGENT: f64 = 30.0;

impl Outline {
    fn new(
        shape: &Silhouette,
        side: ProfileSide,
        top: usize,
        depth: f64,
        ratios: &Ratios,
    ) -> Option<Outline> {
        // The right side of a face seen from its side looks to the image's right.
        let right = side == ProfileSide::Right;
        let edge = shape.edge(right);
        let forward: Vec<f64> = edge
            .iter()
            .map(|e| e.map_or(f64::MIN, |x| if right { x } else { -x }))
            .collect();
        let rows = |a: f64, b: f64| {
            let lo = (top as f64 + a * depth).max(0.0) as usize;
            let hi = ((top as f64 + b * depth) as usize).min(shape.height - 1);
            lo..=hi
        };
        // The nose tip: the row standing out most from the straight line
        // fitted to the edge about where the generic head puts it (the
        // most forward row may be the lips or chin of a head tilted back).
        let expect = ratios.nose_below_top;
        let window: Vec<usize> = rows(expect - 0.3, expect + 0.3)
            .filter(|&y| edge[y].is_some())
            .collect();
        let bump = above_line(&window, &forward);
        let k = (0..window.len()).max_by(|&a, &b| bump[a].total_cmp(&bump[b]))?;
        let nose = window[k];
        let mut sorted = bump.clone();
        sorted.sort_by(f64::total_cmp);
        let prominence = bump[k] - sorted[sorted.len() / 2];
        if prominence.is_nan() || prominence <= 0.02 * depth {
            return None;
        }
        // How far the edge falls back from the nose tip within `a` to `b`
        // head depths of it (rows).
        let back = |a: f64, b: f64| {
            let at =
                |k: f64| (nose as f64 + k * depth).clamp(0.0, (shape.height - 1) as f64) as usize;
            (at(a)..=at(b))
                .filter(|&y| edge[y].is_some())
                .map(|y| forward[nose] - forward[y])
                .fold(0.0, f64::max)
        };
        let peak = back(-0.15, 0.0).min(back(0.0, 0.1));

        // The chin: the front edge's point farthest forward and down at once
        // (its tangent at 45 degrees), about where the generic head puts it.
        let expect = (nose - top) as f64 / depth + ratios.chin_below_nose;
        let chin = rows(expect - 0.15, expect + 0.15)
            .filter(|&y| edge[y].is_some())
            .max_by(|&a, &b| (forward[a] + a as f64).total_cmp(&(forward[b] + b as f64)))?;
        Some(Outline {
            side,
            edge,
            forward,
            nose,
            chin,
            peak,
        })
    }

    /// The edge's point on row `y` (work pixels; the pixel row's centre).
    fn point(&self, y: usize) -> Point2<f64> {
        Point2::new(self.edge[y].unwrap_or(0.0), y as f64 + 0.5)
    }

    /// The most (`max`) or least forward row between rows `a` and `b`.
    fn extreme(&self, a: f64, b: f64, max: bool) -> Option<usize> {
        let lo = a.max(0.0) as usize;
        let hi = (b.max(0.0) as usize).min(self.forward.len() - 1);
        let rows = (lo..=hi).filter(|&r| self.edge[r].is_some());
        let by = |x: &usize, y: &usize| self.forward[*x].total_cmp(&self.forward[*y]);
        if max {
            rows.max_by(by)
        } else {
            rows.min_by(by)
        }
    }

    /// How far the edge on row `y` lies behind the straight line from the
    /// edge's point on row `from` to its point on row `to` (pixels).
    fn behind(&self, from: usize, to: usize, y: usize) -> f64 {
        let (f0, f1) = (self.forward[from], self.forward[to]);
        let rows = (to as f64 - from as f64).max(1.0);
        f0 + (f1 - f0) * (y as f64 - from as f64) / rows - self.forward[y]
    }

    /// The row between rows `a` and `b` deepest behind the straight line
    /// from the edge's point on row `from` to its point on row `to`.
    fn deepest(&self, from: usize, to: usize, a: f64, b: f64) -> Option<usize> {
        let behind = |y: usize| self.behind(from, to, y);
        let lo = a.max(0.0) as usize;
        let hi = (b.max(0.0) as usize).min(self.forward.len() - 1);
        (lo..=hi)
            .filter(|&r| self.edge[r].is_some())
            .max_by(|&x, &y| behind(x).total_cmp(&behind(y)))
    }

    /// The chin feature's row: the front edge's point farthest along
    /// [`CHIN_TANGENT`] below the chin's fold, so that the lower lip above
    /// the fold is never taken for it. The fold: the row deepest behind the
    /// straight line from the edge `reach` rows above the outline's chin to
    /// that chin, where one lies behind it.
    fn chin_point(&self, reach: f64) -> usize {
        let c = self.chin;
        let Some(top) = ((c as f64 - reach).max(0.0) as usize..c).find(|&y| self.edge[y].is_some())
        else {
            return c;
        };
        let fold = self
            .deepest(top, c, top as f64, c as f64)
            .filter(|&y| self.behind(top, c, y) > 1.0)
            .unwrap_or(top);
        let down = CHIN_TANGENT.to_radians().tan();
        let along = |y: usize| self.forward[y] + down * y as f64;
        (fold..=c)
            .filter(|&y| self.edge[y].is_some())
            .max_by(|&a, &b| along(a).total_cmp(&along(b)))
            .unwrap_or(c)
    }

    /// The midline points on the front edge, by row: the glabella the most
    /// forward row near where the layout put it (`laid`, work rows), the
    /// nasion the deepest behind the line from there to the nose tip near
    /// where the layout put it; below the nose tip, each found from the
    /// one before: the least forward row, then the upper lip the most
    /// forward, the mouth's corner the least, the lower lip the most; the
    /// subnasale the row deepest behind the line from the nose tip to the
    /// upper lip (the least forward where no lip is found); and the chin.
    fn midline(&self, depth: f64, laid: [Option<f64>; 2]) -> Vec<(&'static str, usize)> {
        let n = self.nose as f64;
        let d = |k: f64| k * depth;
        let mut out = vec![("nose_tip", self.nose), ("chin", self.chin_point(d(0.15)))];
        // Above the nose, the layout's rows: the brow and the bridge vary
        // too much to be told apart from the nose alone.
        let near = |y: f64| (y - d(0.04), (y + d(0.04)).min(n - d(0.03)));
        let glabella = laid[0].and_then(|y| {
            let (a, b) = near(y);
            self.extreme(a, b, true)
        });
        // The nasion: the deepest point behind the line from the glabella
        // to the nose tip (which a head tilted up or down turns with it),
        // else the least forward.
        let nasion = laid[1].and_then(|y| {
            let (a, b) = near(y);
            match glabella {
                Some(g) => self.deepest(g, self.nose, a, b),
                None => self.extreme(a, b, false),
            }
        });
        for (name, y) in [("glabella", glabella), ("nasion", nasion)] {
            if let Some(y) = y {
                out.push((name, y));
            }
        }
        let below = |from: usize, reach: f64, max: bool| {
            self.extreme(from as f64 + 1.0, from as f64 + d(reach), max)
                .filter(|&y| y < self.chin)
        };
        let Some(sn) = below(self.nose, 0.12, false) else {
            return out;
        };
        let Some(ul) = below(sn, 0.1, true) else {
            out.push(("subnasale", sn));
            return out;
        };
        // The subnasale is the corner where the nose's underside meets the
        // upper lip: the row deepest behind the line from the nose tip to
        // the lip, not the least forward (on a lip that slopes back, its
        // hollow lower down).
        let sn = self
            .deepest(self.nose, ul, n + 1.0, ul as f64 - 1.0)
            .unwrap_or(sn);
        out.push(("subnasale", sn));
        out.push(("lip_upper", ul));
        let Some(st) = below(ul, 0.08, false) else {
            return out;
        };
        if let Some(ll) = below(st, 0.1, true) {
            out.push(("lip_lower", ll));
        }
        out
    }
}
