//! The points found automatically in a photo: placed where its view has
//! none, else offered in place of the user's own ("replace?").
use std::path::PathBuf;

use face_core::camera::{ProfileSide, View};
use face_core::io::views::PairCamera;

use super::FaceApp;
use super::photo_load::{Found, Purpose};
use crate::document::{Mark, slot};
use crate::edit::{Edit, Group};

/// Points found in a photo, offered in place of the user's own.
pub struct Offer {
    /// The photo's view.
    pub view: View,
    /// What was found.
    pub found: Found,
    /// Found in a photo new to the view: the view's points that were not
    /// found belong to the photo before it, and go too.
    pub new_photo: bool,
}

impl FaceApp {
    /// Finds `view`'s points in its photo again, off the UI thread.
    pub(super) fn find_points(&mut self, ctx: &egui::Context, view: View) {
        match self.history.doc.photos[slot(view)].clone() {
            Some(path) => self.start_load(ctx, view, &path, Purpose::FindPoints),
            None => self.say(
                format!("The {view} view has no photo to find points in."),
                true,
            ),
        }
    }

    /// What a new detection of `view` found: placed at once where the view
    /// has no points or only those the last detection placed, else kept
    /// until the user says whether to replace theirs.
    pub(super) fn found_again(&mut self, view: View, found: Option<Result<Found, String>>) {
        let found = match found {
            Some(Ok(found)) if !found.points.is_empty() => found,
            Some(Err(e)) => return self.say(format!("No {view} points found: {e}."), true),
            _ => return self.say(format!("No {view} points found."), true),
        };
        let offer = Offer {
            view,
            found,
            new_photo: false,
        };
        if self.own_marks(view) == 0 {
            let told = self.replace_with(offer, false);
            self.say(told, false);
        } else {
            self.ui.replace = Some(offer);
        }
    }

    /// The answer to "replace your points?".
    pub(super) fn answer_replace(&mut self, replace: bool) {
        let Some(offer) = self.ui.replace.take() else {
            return;
        };
        if replace {
            let told = self.replace_with(offer, false);
            self.say(told, false);
        } else if offer.new_photo {
            // The points the last detection placed were the old photo's:
            // the new one's take their place beside the user's own.
            let view = offer.view;
            let told = self.replace_with(offer, true);
            self.say(format!("Kept your {view} points. {told}"), false);
        } else {
            self.say(format!("Kept your {} points.", offer.view), false);
        }
    }

    /// Puts the points offered over their view's marks (`keep_own`: not
    /// over the user's own), one undo step. Returns what to say.
    fn replace_with(&mut self, offer: Offer, keep_own: bool) -> String {
        let group = self.action();
        let told = self.take_offer(offer, group, keep_own);
        self.history.end_group();
        told
    }

    /// Puts the points offered over their view's marks in the undo step
    /// `group` (`keep_own`: not over the user's own); those of a new
    /// photo's view that were not found are forgotten (but the user's own
    /// where kept). Returns what to say.
    pub(super) fn take_offer(&mut self, offer: Offer, group: Group, keep_own: bool) -> String {
        let Offer {
            view,
            mut found,
            new_photo,
        } = offer;
        let k = slot(view);
        let own: Vec<String> = match keep_own {
            true => self.own_mark_names(view),
            false => Vec::new(),
        };
        found.points.retain(|name, _| !own.contains(name));
        let told = self.place_found(view, found, group.clone(), true);
        if new_photo {
            let stale: Vec<String> = (self.history.doc.marks[k].keys())
                .filter(|name| !self.ui.found[k].contains_key(*name) && !own.contains(name))
                .cloned()
                .collect();
            for name in stale {
                self.history
                    .apply(Edit::Remove { view, name }, Some(group.clone()));
            }
        }
        told
    }

    /// How many of `view`'s marks are the user's: placed by hand, moved,
    /// or hidden (not where the last detection put them).
    pub fn own_marks(&self, view: View) -> usize {
        self.own_mark_names(view).len()
    }

    /// The names of `view`'s marks that are the user's.
    fn own_mark_names(&self, view: View) -> Vec<String> {
        let k = slot(view);
        let found = &self.ui.found[k];
        self.history.doc.marks[k]
            .iter()
            .filter(|(name, mark)| match (mark, found.get(*name)) {
                (Mark::At(p), Some(f)) => *p != f.at,
                _ => true,
            })
            .map(|(name, _)| name.clone())
            .collect()
    }

    /// Places the points `found` in `view`'s photo in the undo step
    /// `group`, and the side a profile shows; `replace`: over the marks
    /// there (else only where the view has none). Returns what to say.
    pub(super) fn place_found(
        &mut self,
        view: View,
        found: Found,
        group: Group,
        replace: bool,
    ) -> String {
        let mut said = format!(
            "Found {} {view} points automatically: drag any that miss.",
            found.points.len()
        );
        match (view, found.landmarks.len()) {
            (_, 0) => {}
            (View::Front, n) => said += &format!(" {n} more landmarks shape the head."),
            (View::Profile, _) => said += " The ear tells how far round the side it was taken.",
        }
        let camera = &self.history.doc.camera;
        if let Some(side) = found.side.filter(|s| *s != camera.side) {
            let camera = PairCamera { side, ..*camera };
            self.history
                .apply(Edit::Camera(camera), Some(group.clone()));
            let name = match side {
                ProfileSide::Right => "right",
                ProfileSide::Left => "left",
            };
            said += &format!(" It shows the {name} side of the face.");
        }
        // The view's points neither found nor marked already.
        let doc = &self.history.doc;
        let model = &self.model.model;
        let left = crate::initial_marks::expected(model, view, doc.camera.side)
            .map(|i| &model.features[i].name)
            .filter(|n| !found.points.contains_key(*n) && !doc.marks[slot(view)].contains_key(*n))
            .count();
        match left {
            0 => {}
            1 => said += " One other is yours: \"Place missing\" lays it out.",
            n => said += &format!(" {n} others are yours: \"Place missing\" lays them out."),
        }
        let marks = found.marks();
        let edit = match replace {
            true => Edit::MoveMany { view, marks },
            false => Edit::Layout { view, marks },
        };
        let landmarks = found.landmarks;
        self.history
            .apply(Edit::Landmarks { view, landmarks }, Some(group.clone()));
        let sd = (found.points.iter())
            .map(|(name, f)| (name.clone(), (f.at, f.sd_px())))
            .collect();
        self.history
            .apply(Edit::FoundSd { view, sd }, Some(group.clone()));
        self.history.apply(edit, Some(group));
        let k = slot(view);
        let photo = self.history.doc.photos[k].clone();
        self.ui.found_by_photo[k].insert(photo, found.points.clone());
        self.ui.found[k] = found.points;
        said
    }

    /// After an undo or redo: a view whose photo it changed (from
    /// `before`) takes what was found in the photo it now shows, and an
    /// offer of another photo's points waits no more.
    pub(super) fn recall_found(&mut self, before: &[Option<PathBuf>; 2]) {
        for (k, before) in before.iter().enumerate() {
            let photo = &self.history.doc.photos[k];
            if photo != before {
                self.ui.found[k] = (self.ui.found_by_photo[k].get(photo))
                    .cloned()
                    .unwrap_or_default();
                if self.ui.replace.as_ref().is_some_and(|o| slot(o.view) == k) {
                    self.ui.replace = None;
                }
            }
        }
    }
}
