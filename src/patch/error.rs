/// Why a patch could not be generated. Every failure of generation is one of these; a
/// generated patch is never returned unless it passes [`super::verify()`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// The settings fail [`GenerationConfig::validate_for`](super::GenerationConfig::validate_for), the
    /// patterns' period is not positive, or a crossing's time, position or speed is out of range;
    /// the text says which. Fix the settings or the pattern data.
    #[error("invalid generation settings: {0}")]
    InvalidConfig(String),
    /// The input does not bring one face pattern per polygon face.
    #[error("the polygon has {polygon} faces but {patterns} face patterns were given")]
    FaceCount {
        /// Faces (vertices) of the input's polygon.
        polygon: usize,
        /// Face patterns in the input.
        patterns: usize,
    },
    /// The input does not bring one pattern per portal of the template.
    #[error("template `{template}` has {expected} portals but {got} portal patterns were given")]
    PortalCount {
        /// Name of the patch template.
        template: String,
        /// Portals the template declares.
        expected: usize,
        /// Portal patterns in the input.
        got: usize,
    },
    /// A face's pattern has another period than face 0's (beyond 1e-9 s): generate every
    /// pattern of a patch with the same period.
    #[error(
        "face {face}: pattern `{pattern}` has period {period} s, the patch {expected} s; all patterns of a patch share one period"
    )]
    PeriodMismatch {
        /// Index of the face (portals follow the polygon's faces).
        face: usize,
        /// The pattern's id, `name#variant@length`.
        pattern: String,
        /// The pattern's period, seconds.
        period: f64,
        /// The patch's period (face 0's pattern), seconds.
        expected: f64,
    },
    /// A pattern was generated for another edge length than its face's (off by more than
    /// 0.1 %, or 1 mm on faces under 1 m): generate it for this face's length.
    #[error("face {face}: pattern `{pattern}` is {pattern_length:.3} m long but the face is {face_length:.3} m")]
    LengthMismatch {
        /// Index of the face (portals follow the polygon's faces).
        face: usize,
        /// The pattern's id, `name#variant@length`.
        pattern: String,
        /// Edge length the pattern was made for, metres.
        pattern_length: f32,
        /// Length of the face, metres.
        face_length: f32,
    },
    /// The template's rule for this polygon face does not list the pattern's kind: pick a
    /// pattern of a kind the face accepts.
    #[error("face {face}: template `{template}` does not accept pattern `{pattern}` there")]
    PatternNotAccepted {
        /// Index of the polygon face.
        face: usize,
        /// Name of the patch template.
        template: String,
        /// The pattern's id, `name#variant@length`.
        pattern: String,
    },
    /// Over all faces and portals, the number of walkers entering the patch per period is not
    /// the number leaving it (the book's Σ in = Σ out condition).
    #[error("the patterns bring {inputs} inputs but {outputs} outputs: Σ in must equal Σ out")]
    Unbalanced {
        /// Input crossings per period.
        inputs: usize,
        /// Output crossings per period.
        outputs: usize,
    },
    /// A face has more inputs than there are outputs on the other faces, so some walker would
    /// have to leave by the face it came in by. Also returned (face 0, every input, 0 outputs
    /// elsewhere) when no pairing of every input to an output on another face exists.
    #[error("face {face} has {inputs} inputs but only {outputs_elsewhere} outputs lie on other faces")]
    NoWayOut {
        /// Index of the face (portals follow the polygon's faces).
        face: usize,
        /// Input crossings on that face per period.
        inputs: usize,
        /// Output crossings on all other faces per period.
        outputs_elsewhere: usize,
    },
    /// Held on the edge normal, the walker of this crossing would leave the patch or come
    /// within a body radius of another face (a crossing next to an acute corner): use another
    /// pattern variant or a larger end margin.
    #[error(
        "face {face}, crossing {point}: a walker crossing there leaves the patch within {hold:.2} s (too close to a corner)"
    )]
    CrossingLeavesPatch {
        /// Index of the face (portals follow the polygon's faces).
        face: usize,
        /// Index of the crossing in that face's pattern.
        point: usize,
        /// How long the crossing is held on the edge normal, seconds.
        hold: f64,
    },
    /// Two held crossings, or a held crossing and another one's ghost, come closer than
    /// 2r + 5 cm: held walkers cannot dodge each other.
    #[error(
        "crossings {a:?} and {b:?} (face, point) come {distance:.2} m close while both are held on their edge normals; use another pattern variant"
    )]
    CrossingsCollide {
        /// The first crossing, as (face index, point index).
        a: (usize, usize),
        /// The second crossing (or ghost), as (face index, point index).
        b: (usize, usize),
        /// Their closest approach, metres.
        distance: f64,
    },
    /// The walkers' discs would cover more than 30 % of the patch on average: use sparser
    /// patterns or a larger patch.
    #[error("{walkers:.1} walkers present on average in {area:.1} m² is more than the patch can hold")]
    InfeasibleDensity {
        /// Mean number of walkers present (Σ durations / π).
        walkers: f64,
        /// Area of the patch's polygon, m².
        area: f32,
    },
    /// A fixed obstacle of the template does not lie inside the patch's polygon.
    #[error("object `{object}` does not fit: {why}")]
    ObjectDoesNotFit {
        /// Kind of the object, as the template names it.
        object: String,
        /// What is wrong, with the offending vertex.
        why: String,
    },
    /// The template (or a face's pattern) names something the data set does not hold: add it
    /// to the catalogue or the patterns, or fix the name.
    #[error("unknown {what} `{name}` in template `{template}`")]
    Unknown {
        /// What was looked up: `"pattern"`, `"static object"` or `"endogenous object"`.
        what: &'static str,
        /// The name that was not found.
        name: String,
        /// Name of the patch template.
        template: String,
    },
    /// A paired walker finds no path within the walker limits, even over more periods; fails
    /// the attempt, and is returned if it happens on the last one.
    #[error("walker from face {face_in} to face {face_out}: {why}")]
    InfeasibleTrajectory {
        /// Face of its input crossing (portals follow the polygon's faces).
        face_in: usize,
        /// Face of its output crossing.
        face_out: usize,
        /// Why no trajectory fits (with the cruise speed it would need, where known).
        why: String,
    },
    /// After collision avoidance the last attempt's patch still fails [`super::verify()`]: try
    /// another seed or more attempts.
    #[error("collision avoidance left {violations} violations after {attempts} attempts (first: {first})")]
    Unresolved {
        /// Attempts made (new pairings).
        attempts: u32,
        /// Violations in the last attempt's report.
        violations: usize,
        /// The first of them, as [`super::Violation`] displays it.
        first: String,
        /// The polygon faces the walkers those violations name cross, most named first (what
        /// a caller that may empty faces, like the top-down city, should empty first).
        faces: Vec<usize>,
    },
}
