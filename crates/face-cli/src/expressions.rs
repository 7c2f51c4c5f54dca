//! The expressions a head is written with (`--expressions`).
use std::path::Path;
use std::time::Instant;

use anyhow::anyhow;
use face_core::adapt::Adaptation;
use face_core::expressions::{Carried, Transfer};
use face_core::io::definition::LoadedModel;
use face_core::io::output::{expressions_of, extension};
use face_core::io::views::Units;

use crate::{AdaptArgs, ExpressionsArg, Failure, TransferArg};

/// Expressions carried onto a head, and how long that took.
pub(crate) struct Made {
    pub carried: Carried,
    pub how: Transfer,
    pub seconds: f64,
}

/// The expressions `args` ask of `a`'s head written to `out`: by default
/// the model's where it has them and `out` is a GLB. Asked of a model
/// without any: an error; asked of an OBJ: a warning (OBJ has no morph
/// targets).
pub(crate) fn make(
    args: &AdaptArgs,
    model: &LoadedModel,
    a: &Adaptation,
    units: Units,
    out: &Path,
) -> Result<(Option<Made>, Vec<String>), Failure> {
    let asked = args.expressions == Some(ExpressionsArg::Arkit);
    // A transfer asked for where no expressions are written does nothing.
    let unused = || match args.expression_transfer {
        Some(_) => vec!["--expression-transfer has no effect: no expressions are written".into()],
        None => Vec::new(),
    };
    if args.expressions == Some(ExpressionsArg::None) {
        return Ok((None, unused()));
    }
    if model.model.expressions().is_none() {
        return match asked {
            true => Err(Failure::Input(anyhow!(
                "--expressions arkit: the model {} has no expressions (its definition has no [expressions] table)",
                args.model
                    .as_deref()
                    .map_or("(the shipped head)".into(), |p| p.display().to_string())
            ))),
            false => Ok((None, unused())),
        };
    }
    if extension(out).as_deref() == Some("obj") {
        let warning = "OBJ cannot carry the expressions (morph targets): write a .glb for them";
        return Ok((
            None,
            if asked {
                vec![warning.into()]
            } else {
                unused()
            },
        ));
    }
    let t = Instant::now();
    let how: Transfer = args.expression_transfer.unwrap_or(TransferArg::Copy).into();
    let carried = expressions_of(model, a, units, how);
    Ok((
        carried.map(|carried| Made {
            carried,
            how,
            seconds: t.elapsed().as_secs_f64(),
        }),
        Vec::new(),
    ))
}
