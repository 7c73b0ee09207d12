/// Why a patch could not be generated. Every failure of generation is one of these; a
/// generated patch is never returned unless it passes [`super::verify()`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("invalid generation settings: {0}")]
    InvalidConfig(String),
    #[error("the polygon has {polygon} faces but {patterns} face patterns were given")]
    FaceCount { polygon: usize, patterns: usize },
    #[error("template `{template}` has {expected} portals but {got} portal patterns were given")]
    PortalCount { template: String, expected: usize, got: usize },
    #[error(
        "face {face}: pattern `{pattern}` has period {period} s, the patch {expected} s; all patterns of a patch share one period"
    )]
    PeriodMismatch { face: usize, pattern: String, period: f64, expected: f64 },
    #[error("face {face}: pattern `{pattern}` is {pattern_length:.3} m long but the face is {face_length:.3} m")]
    LengthMismatch { face: usize, pattern: String, pattern_length: f32, face_length: f32 },
    #[error("face {face}: template `{template}` does not accept pattern `{pattern}` there")]
    PatternNotAccepted { face: usize, template: String, pattern: String },
    #[error("the patterns bring {inputs} inputs but {outputs} outputs: Σ in must equal Σ out")]
    Unbalanced { inputs: usize, outputs: usize },
    #[error("face {face} has {inputs} inputs but only {outputs_elsewhere} outputs lie on other faces")]
    NoWayOut { face: usize, inputs: usize, outputs_elsewhere: usize },
    #[error(
        "face {face}, crossing {point}: a walker crossing there leaves the patch within {hold:.2} s (too close to a corner)"
    )]
    CrossingLeavesPatch { face: usize, point: usize, hold: f64 },
    #[error(
        "crossings {a:?} and {b:?} (face, point) come {distance:.2} m close while both are held on their edge normals; use another pattern variant"
    )]
    CrossingsCollide { a: (usize, usize), b: (usize, usize), distance: f64 },
    #[error("{walkers:.1} walkers present on average in {area:.1} m² is more than the patch can hold")]
    InfeasibleDensity { walkers: f64, area: f32 },
    #[error("object `{object}` does not fit: {why}")]
    ObjectDoesNotFit { object: String, why: String },
    #[error("unknown {what} `{name}` in template `{template}`")]
    Unknown { what: &'static str, name: String, template: String },
    #[error("walker from face {face_in} to face {face_out}: {why}")]
    InfeasibleTrajectory { face_in: usize, face_out: usize, why: String },
    #[error("collision avoidance left {violations} violations after {attempts} attempts (first: {first})")]
    Unresolved { attempts: u32, violations: usize, first: String },
}
