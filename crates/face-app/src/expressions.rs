//! The expressions panel: a slider per expression of the model, grouped by
//! the name's prefix, and a few presets. The weights are a view setting
//! ([`crate::app::UiState::expressions`]): they pose the 3D view's head and
//! nothing else — not the document, its history, the project or the
//! exported head (whose GLB carries the expressions as morph targets at
//! weight zero).
use egui::RichText;
use face_core::expressions::Expressions;

use crate::app::{Command, FaceApp};

/// The groups, by the name's prefix (ARKit's names: `browDown_L`, `jawOpen`,
/// …); a name with none of these prefixes is in "Other".
const GROUPS: [(&str, &str); 6] = [
    ("brow", "Brow"),
    ("eye", "Eye"),
    ("cheek", "Cheek"),
    ("jaw", "Jaw"),
    ("mouth", "Mouth"),
    ("nose", "Nose"),
];

/// A preset: its button and the weights it sets (every other weight is
/// zero). Names the model lacks are left out; a preset with none of its
/// names in the model is disabled.
pub struct Preset {
    /// The button's text.
    pub label: &'static str,
    /// Expression name -> weight.
    pub weights: &'static [(&'static str, f32)],
}

/// The presets, on ARKit's names.
pub const PRESETS: [Preset; 3] = [
    Preset {
        label: "Smile",
        weights: &[("mouthSmile_L", 0.8), ("mouthSmile_R", 0.8)],
    },
    Preset {
        label: "Jaw open",
        weights: &[("jawOpen", 0.7)],
    },
    Preset {
        label: "Blink",
        weights: &[("eyeBlink_L", 1.0), ("eyeBlink_R", 1.0)],
    },
];

impl Preset {
    /// The weights of `names`, in their order: this preset's, zero for the
    /// rest; `None` where the model has none of the preset's names.
    pub fn weights_of(&self, names: &[String]) -> Option<Vec<f32>> {
        let mut out = vec![0.0; names.len()];
        let mut any = false;
        for (name, w) in self.weights {
            if let Some(k) = names.iter().position(|n| n == name) {
                out[k] = *w;
                any = true;
            }
        }
        any.then_some(out)
    }
}

/// The group of an expression's name ("Other" where no prefix matches).
pub fn group_of(name: &str) -> &'static str {
    GROUPS
        .iter()
        .find(|(prefix, _)| name.starts_with(prefix))
        .map_or("Other", |(_, group)| group)
}

/// The "Expressions" section under the 3D view: presets, Reset, and one
/// slider (0 to 1) per expression in collapsible groups. Hidden while there
/// is no adapted head (the 3D view says so); a line where the model has no
/// expressions.
pub fn expressions_ui(ui: &mut egui::Ui, app: &FaceApp) -> Vec<Command> {
    let mut out = Vec::new();
    if app.adaptation().is_none() {
        return out;
    }
    let Some(expressions) = app.model().model.expressions() else {
        ui.label(RichText::new("Expressions: this head model has none.").weak());
        ui.separator();
        return out;
    };
    let shown = &app.ui.expressions;
    let set = shown.iter().filter(|&&w| w != 0.0).count();
    let title = match set {
        0 => format!("Expressions ({})", expressions.len()),
        n => format!("Expressions ({}) · {n} set", expressions.len()),
    };
    egui::CollapsingHeader::new(title)
        .id_salt("expressions")
        .default_open(false)
        .show(ui, |ui| {
            if let Some(w) = body_ui(ui, expressions, shown) {
                out.push(Command::Expressions(w));
            }
        });
    ui.separator();
    out
}

/// The section's content; the new weights where the user changed them.
fn body_ui(ui: &mut egui::Ui, expressions: &Expressions, shown: &[f32]) -> Option<Vec<f32>> {
    let names = expressions.names();
    let mut weights: Vec<f32> = (0..names.len())
        .map(|k| shown.get(k).copied().unwrap_or(0.0))
        .collect();
    let mut changed = false;
    ui.horizontal_wrapped(|ui| {
        for preset in &PRESETS {
            let to = preset.weights_of(names);
            let r = ui
                .add_enabled(to.is_some(), egui::Button::new(preset.label))
                .on_disabled_hover_text("this head model has none of the preset's expressions");
            if r.clicked()
                && let Some(to) = to
            {
                weights = to;
                changed = true;
            }
        }
        let any = weights.iter().any(|&w| w != 0.0);
        if ui
            .add_enabled(any, egui::Button::new("Reset"))
            .on_hover_text("every weight back to zero: the neutral face")
            .clicked()
        {
            weights.fill(0.0);
            changed = true;
        }
    });
    ui.add(
        egui::Label::new(
            RichText::new(
                "Poses the 3D view only: not saved, not undone. The exported GLB carries \
                 them as morph targets, at zero. The dots stay on the neutral face.",
            )
            .small()
            .weak(),
        )
        .wrap(),
    );
    let mut groups: Vec<&str> = GROUPS.iter().map(|(_, g)| *g).collect();
    groups.push("Other");
    for group in groups {
        let members: Vec<usize> = (0..names.len())
            .filter(|&k| group_of(&names[k]) == group)
            .collect();
        if members.is_empty() {
            continue;
        }
        let set = members.iter().filter(|&&k| weights[k] != 0.0).count();
        let title = match set {
            0 => format!("{group} ({})", members.len()),
            n => format!("{group} ({}) · {n} set", members.len()),
        };
        egui::CollapsingHeader::new(title)
            .id_salt(("expression group", group))
            .default_open(false)
            .show(ui, |ui| {
                for &k in &members {
                    let r = ui.add(
                        egui::Slider::new(&mut weights[k], 0.0..=1.0)
                            .fixed_decimals(2)
                            .text(&names[k]),
                    );
                    changed |= r.changed();
                }
            });
    }
    changed.then_some(weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arkit_names_fall_in_their_groups() {
        assert_eq!(group_of("browDown_L"), "Brow");
        assert_eq!(group_of("eyeBlink_R"), "Eye");
        assert_eq!(group_of("cheekPuff_L"), "Cheek");
        assert_eq!(group_of("jawOpen"), "Jaw");
        assert_eq!(group_of("mouthSmile_L"), "Mouth");
        assert_eq!(group_of("noseSneer_R"), "Nose");
        assert_eq!(group_of("tongueOut"), "Other");
    }

    #[test]
    fn a_preset_sets_its_weights_and_zeroes_the_rest() {
        let names: Vec<String> = ["jawOpen", "mouthSmile_R", "mouthSmile_L", "eyeBlink_L"]
            .map(String::from)
            .to_vec();
        assert_eq!(
            PRESETS[0].weights_of(&names),
            Some(vec![0.0, 0.8, 0.8, 0.0])
        );
        assert_eq!(
            PRESETS[1].weights_of(&names),
            Some(vec![0.7, 0.0, 0.0, 0.0])
        );
        // Half a blink's names: the one there.
        assert_eq!(
            PRESETS[2].weights_of(&names),
            Some(vec![0.0, 0.0, 0.0, 1.0])
        );
        assert_eq!(PRESETS[1].weights_of(&["other".to_string()]), None);
    }
}
