//! Pattern assembly (book 7.7.3): the patch's faces from its polygon and patterns, checked
//! against the book's two conditions and everything else generation relies on.
//!
//! One period for all patterns, pattern length = face length, kinds accepted by the
//! template's face rule, every crossing inside its face and period with a positive speed,
//! Σ in = Σ out, and every face's inputs able to reach outputs on *other* faces (Hall's
//! condition: a face's inputs are at most the outputs elsewhere). Each failure is a typed
//! [`GenerateError`]. What the held crossings need (inside the patch, apart from each other
//! and from the ghosts) is checked next, in `crossings`.

use super::config::GenerationConfig;
use super::error::GenerateError;
use super::input::PatchInput;
use super::patch::Face;
use crate::template::{DataSet, PatchTemplate};

/// Checks the book's two assembly conditions and everything a patch needs of its faces.
pub(super) fn assemble(
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
) -> Result<Vec<Face>, GenerateError> {
    let n = input.polygon.len();
    if input.faces.len() != n {
        return Err(GenerateError::FaceCount { polygon: n, patterns: input.faces.len() });
    }
    if input.portals.len() != template.portals.len() {
        return Err(GenerateError::PortalCount {
            template: template.name.clone(),
            expected: template.portals.len(),
            got: input.portals.len(),
        });
    }
    let mut faces: Vec<Face> = input
        .faces
        .iter()
        .enumerate()
        .map(|(i, (pattern, reversed))| {
            let (a, b) = input.polygon.face(i);
            Face { a, b, pattern: pattern.clone(), reversed: *reversed }
        })
        .collect();
    for (spec, pattern) in template.portals.iter().zip(&input.portals) {
        faces.push(Face { a: spec.a, b: spec.b, pattern: pattern.clone(), reversed: false });
    }
    let period = faces[0].pattern.period;
    if !(period.is_finite() && period > 0.0) {
        return Err(GenerateError::InvalidConfig(format!("period {period} s must be positive")));
    }
    let (mut inputs, mut outputs) = (0usize, 0usize);
    for (i, f) in faces.iter().enumerate() {
        if (f.pattern.period - period).abs() > 1e-9 {
            return Err(GenerateError::PeriodMismatch {
                face: i,
                pattern: f.pattern.id(),
                period: f.pattern.period,
                expected: period,
            });
        }
        let len = f.length();
        if (f.pattern.length - len).abs() > 1e-3 * len.max(1.0) {
            return Err(GenerateError::LengthMismatch {
                face: i,
                pattern: f.pattern.id(),
                pattern_length: f.pattern.length,
                face_length: len,
            });
        }
        if i < n {
            let spec = data.patterns.get(&f.pattern.name).ok_or_else(|| GenerateError::Unknown {
                what: "pattern",
                name: f.pattern.name.clone(),
                template: template.name.clone(),
            })?;
            if !template.rule(i, n).accepts(spec) {
                return Err(GenerateError::PatternNotAccepted {
                    face: i,
                    template: template.name.clone(),
                    pattern: f.pattern.id(),
                });
            }
        }
        for p in &f.pattern.points {
            if !(p.t.is_finite()
                && (0.0..period).contains(&p.t)
                && p.u.is_finite()
                && p.speed.is_finite()
                && p.speed > 0.0)
            {
                return Err(GenerateError::InvalidConfig(format!("face {i}: crossing {p:?} is out of range")));
            }
            if f.is_input(p) { inputs += 1 } else { outputs += 1 }
        }
    }
    if inputs != outputs {
        return Err(GenerateError::Unbalanced { inputs, outputs });
    }
    for (i, f) in faces.iter().enumerate() {
        let here_in = f.pattern.points.iter().filter(|p| f.is_input(p)).count();
        let here_out = f.pattern.points.len() - here_in;
        if here_in > outputs - here_out {
            return Err(GenerateError::NoWayOut { face: i, inputs: here_in, outputs_elsewhere: outputs - here_out });
        }
    }
    let _ = config;
    Ok(faces)
}
