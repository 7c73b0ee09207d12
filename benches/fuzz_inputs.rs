//! Fuzzing pass over the input readers (issue 14): seeded byte- and token-level mutations of
//! the shipped files, fed to the GeoJSON reader (+ partition), the RON data loader, the world
//! recipe loader and the patch library reader (+ verify). Outside CI: a benchmark-style run.
//!
//! ```sh
//! cargo bench --no-default-features --bench fuzz_inputs -- --cases 10000
//! cargo bench --no-default-features --bench fuzz_inputs -- --reader geojson --case 123 --dump
//! ```
//!
//! Every case is reproducible from (seed, reader, case index): its RNG is ChaCha8 seeded with
//! `seed::mix` of those. Each case runs under `catch_unwind` with a quiet panic hook; it is
//! classified accepted / refused (by error variant and first words) / panic / slow, and every
//! error message met is checked to be one non-empty line. The run exits non-zero on a panic,
//! and a watchdog ends it (printing the case) if one case hangs. Panic and slow inputs are
//! written to `$CARGO_TARGET_TMPDIR/fuzz_inputs/`.

use std::collections::BTreeMap;
use std::fmt::{Debug, Display};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crowdpatch::library::{BakeOptions, LibraryStore, bake, check_patch, meta_checksum, random_input, row_checksum};
use crowdpatch::patch::GenerationConfig;
use crowdpatch::seed::mix;
use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, partition, read_map};
use crowdpatch::world::{CellId, StreetLayout, StreetRecipe};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

const READERS: [&str; 4] = ["geojson", "dataset", "recipe", "library"];

// ---------------------------------------------------------------------------------------------
// Command line

struct Args {
    cases: u64,
    readers: Vec<String>,
    /// Run only this case index (with `--dump`, write its input).
    case: Option<u64>,
    seed: u64,
    slow_ms: u64,
    hang_s: u64,
    dump: bool,
}

fn parse_args() -> Args {
    // Small by default so that `cargo test --benches` stays quick.
    let mut a = Args { cases: 200, readers: Vec::new(), case: None, seed: 0, slow_ms: 2000, hang_s: 120, dump: false };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = |name: &str| -> u64 {
            let v = it.next().unwrap_or_else(|| usage(&format!("{name} needs a value")));
            v.parse().unwrap_or_else(|_| usage(&format!("{name} {v}: not a number")))
        };
        match flag.as_str() {
            "--cases" => a.cases = value("--cases"),
            "--case" => a.case = Some(value("--case")),
            "--seed" => a.seed = value("--seed"),
            "--slow-ms" => a.slow_ms = value("--slow-ms"),
            "--hang-s" => a.hang_s = value("--hang-s"),
            "--dump" => a.dump = true,
            "--reader" => {
                let v = it.next().unwrap_or_else(|| usage("--reader needs a value"));
                a.readers.extend(v.split(',').map(str::to_owned));
            }
            // `cargo bench` appends `--bench`; `cargo test` may pass harness flags.
            "--bench" | "--nocapture" | "--quiet" | "-q" => {}
            "--help" | "-h" => usage(""),
            other => eprintln!("fuzz_inputs: ignoring argument `{other}`"),
        }
    }
    if let Some(bad) = a.readers.iter().find(|r| !READERS.contains(&r.as_str())) {
        usage(&format!("unknown reader `{bad}`"));
    }
    if a.readers.is_empty() {
        a.readers = READERS.iter().map(|s| (*s).to_owned()).collect();
    }
    a
}

fn usage(why: &str) -> ! {
    if !why.is_empty() {
        eprintln!("fuzz_inputs: {why}");
    }
    eprintln!(
        "usage: fuzz_inputs [--cases N] [--reader {}[,…]] [--case I] [--seed S] [--slow-ms MS] [--hang-s S] [--dump]",
        READERS.join("|")
    );
    std::process::exit(2)
}

// ---------------------------------------------------------------------------------------------
// Mutations. Text inputs are mutated mostly at token level so that many cases still parse
// and reach the semantic checks; bytes are mutated too, for the syntax paths.

/// Extreme numeric tokens: overflow, underflow to subnormal, negative zero, integer overflow.
const NUMBERS: [&str; 22] = [
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "1e-320",
    "9999999999999999999",
    "-9999999999999999999",
    "18446744073709551616",
    "4294967296",
    "NaN",
    "inf",
    "-inf",
    "1e-7",
    "-1",
    "0.5",
    "65536",
    "1000000",
    "3.4028236e38",
    "1e-45",
    "100",
];

/// Interesting bytes to overwrite with.
const BYTES: [u8; 18] =
    [0, 0xff, b'"', b'{', b'}', b'[', b']', b'(', b')', b',', b':', b'-', b'0', b'9', b'e', b'.', b'\n', 0x80];

/// Short runs to insert.
const RUNS: [&str; 12] = ["NaN", "inf", "-", "0", "1e308", "\"", "{", "[", "\\u0000", "é", "\u{feff}", ",,"];

/// Replacement strings (as source text, quotes included): empty, a newline inside, a NUL, long.
fn interesting_string(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..6) {
        0 => "\"\"".into(),
        1 => "\"a\\nb\"".into(),
        2 => "\"\\u0000\"".into(),
        3 => format!("\"{}\"", "x".repeat(10_000)),
        4 => "\"|\"".into(),
        _ => "\"../x\"".into(),
    }
}

const IDENTS: [&str; 10] = ["true", "false", "None", "Some", "NaN", "inf", "Random", "Empty", "null", "Feature"];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Number,
    Ident,
    Str,
    Open,
    Close,
    Punct,
}

/// A token of a RON or JSON text: its byte range and kind (whitespace and comments skipped).
#[derive(Clone, Copy, Debug)]
struct Token {
    start: usize,
    end: usize,
    kind: Kind,
}

fn tokenize(s: &[u8]) -> Vec<Token> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let c = s[i];
        let start = i;
        let kind = if c.is_ascii_whitespace() {
            i += 1;
            continue;
        } else if s[i..].starts_with(b"//") {
            while i < s.len() && s[i] != b'\n' {
                i += 1;
            }
            continue;
        } else if c == b'"' {
            i += 1;
            while i < s.len() && s[i] != b'"' {
                i += if s[i] == b'\\' { 2 } else { 1 };
            }
            i = (i + 1).min(s.len());
            Kind::Str
        } else if c.is_ascii_digit() || (matches!(c, b'-' | b'+') && s.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            i += 1;
            while i < s.len()
                && (s[i].is_ascii_alphanumeric()
                    || s[i] == b'.'
                    || s[i] == b'_'
                    || (matches!(s[i], b'+' | b'-') && matches!(s[i - 1], b'e' | b'E')))
            {
                i += 1;
            }
            Kind::Number
        } else if c.is_ascii_alphabetic() || c == b'_' {
            while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_') {
                i += 1;
            }
            Kind::Ident
        } else {
            i += 1;
            match c {
                b'(' | b'[' | b'{' => Kind::Open,
                b')' | b']' | b'}' => Kind::Close,
                _ => Kind::Punct,
            }
        };
        out.push(Token { start, end: i.min(s.len()), kind });
    }
    out
}

fn show(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(bytes);
    let s: String = s.chars().take(40).collect();
    format!("{s:?}")
}

fn splice(buf: &mut Vec<u8>, range: std::ops::Range<usize>, with: &[u8]) {
    buf.splice(range, with.iter().copied());
}

/// One byte-level mutation of `buf`; returns what it did.
fn mutate_bytes(buf: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    if buf.is_empty() {
        buf.push(b'{');
        return "empty input: insert `{`".into();
    }
    let n = buf.len();
    let pos = rng.random_range(0..n);
    match rng.random_range(0..6) {
        0 => {
            let bit = rng.random_range(0..8);
            buf[pos] ^= 1 << bit;
            format!("flip bit {bit} of byte {pos}")
        }
        1 => {
            let b = BYTES[rng.random_range(0..BYTES.len())];
            let old = buf[pos];
            buf[pos] = b;
            format!("overwrite byte {pos} {old:#04x} with {b:#04x}")
        }
        2 => {
            let run = RUNS[rng.random_range(0..RUNS.len())];
            splice(buf, pos..pos, run.as_bytes());
            format!("insert {run:?} at byte {pos}")
        }
        3 => {
            let len = rng.random_range(1..=16).min(n - pos);
            let gone = show(&buf[pos..pos + len]);
            splice(buf, pos..pos + len, &[]);
            format!("delete {len} bytes at {pos} ({gone})")
        }
        4 => {
            buf.truncate(pos);
            format!("truncate to {pos} bytes (of {n})")
        }
        _ => {
            let len = rng.random_range(1..=(n / 4).clamp(1, 256)).min(n - pos);
            let chunk = buf[pos..pos + len].to_vec();
            let at = rng.random_range(0..=n);
            splice(buf, at..at, &chunk);
            format!("duplicate {len} bytes from {pos} ({}) at {at}", show(&chunk))
        }
    }
}

/// The index of the token closing the group opened at `open`, if any.
fn matching_close(tokens: &[Token], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (i, t) in tokens.iter().enumerate().skip(open) {
        match t.kind {
            Kind::Open => depth += 1,
            Kind::Close => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// A random token of `kind`, if the text has one.
fn pick(tokens: &[Token], kind: Kind, rng: &mut ChaCha8Rng) -> Option<Token> {
    let of: Vec<Token> = tokens.iter().copied().filter(|t| t.kind == kind).collect();
    (!of.is_empty()).then(|| of[rng.random_range(0..of.len())])
}

/// The index of a random opening bracket.
fn pick_open(tokens: &[Token], rng: &mut ChaCha8Rng) -> Option<usize> {
    let open: Vec<usize> = tokens.iter().enumerate().filter(|(_, t)| t.kind == Kind::Open).map(|(i, _)| i).collect();
    (!open.is_empty()).then(|| open[rng.random_range(0..open.len())])
}

/// A number slightly off `text`'s value (relative 1e-9 .. 1e-3), to make near-degenerate
/// geometry rather than nonsense.
fn nudge(text: &str, rng: &mut ChaCha8Rng) -> Option<String> {
    let v: f64 = text.parse().ok()?;
    let rel = [1e-9, 1e-7, 1e-5, 1e-3][rng.random_range(0..4)];
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let w = if v == 0.0 { sign * rel } else { v * (1.0 + sign * rel) };
    Some(format!("{w:?}"))
}

/// One token-level mutation of the text in `buf`; `None` when the text lacks the token kind
/// the drawn mutation needs (the caller draws again).
fn mutate_tokens(buf: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> Option<String> {
    let tokens = tokenize(buf);
    if tokens.is_empty() {
        return None;
    }
    let text = |t: Token, buf: &[u8]| String::from_utf8_lossy(&buf[t.start..t.end]).into_owned();
    let (range, with, what) = match rng.random_range(0..10) {
        0..=2 => {
            let t = pick(&tokens, Kind::Number, rng)?;
            let new = NUMBERS[rng.random_range(0..NUMBERS.len())].to_owned();
            (t.start..t.end, new, "number")
        }
        3 => {
            let (t, u) = (pick(&tokens, Kind::Number, rng)?, pick(&tokens, Kind::Number, rng)?);
            (t.start..t.end, text(u, buf), "number (copy of another)")
        }
        4 => {
            let t = pick(&tokens, Kind::Number, rng)?;
            (t.start..t.end, nudge(&text(t, buf), rng)?, "number (nudged)")
        }
        5 => {
            let t = pick(&tokens, Kind::Str, rng)?;
            let new =
                if rng.random_bool(0.5) { text(pick(&tokens, Kind::Str, rng)?, buf) } else { interesting_string(rng) };
            (t.start..t.end, new, "string")
        }
        6 => {
            let t = pick(&tokens, Kind::Ident, rng)?;
            let new = if rng.random_bool(0.5) {
                text(pick(&tokens, Kind::Ident, rng)?, buf)
            } else {
                IDENTS[rng.random_range(0..IDENTS.len())].to_owned()
            };
            (t.start..t.end, new, "identifier")
        }
        7 => {
            // A whole bracketed group (a list element, a vertex, a feature) duplicated after itself.
            let o = pick_open(&tokens, rng)?;
            let c = matching_close(&tokens, o)?;
            let group = String::from_utf8_lossy(&buf[tokens[o].start..tokens[c].end]).into_owned();
            let at = tokens[c].end;
            (at..at, format!(", {group}"), "group duplicated after itself")
        }
        8 => {
            // A whole group deleted, with the comma after it.
            let o = pick_open(&tokens, rng)?;
            let c = matching_close(&tokens, o)?;
            let end = match tokens.get(c + 1) {
                Some(t) if buf[t.start] == b',' => t.end,
                _ => tokens[c].end,
            };
            (tokens[o].start..end, String::new(), "group deleted")
        }
        _ => {
            let i = rng.random_range(0..tokens.len());
            let len = rng.random_range(1..=3).min(tokens.len() - i);
            (tokens[i].start..tokens[i + len - 1].end, String::new(), "tokens deleted")
        }
    };
    let old = show(&buf[range.clone()]);
    let at = range.start;
    splice(buf, range, with.as_bytes());
    Some(format!("{what} at byte {at}: {old} -> {}", show(with.as_bytes())))
}

/// 1 to 4 mutations (mostly 1), token-level with probability `token_p`; returns their list.
fn mutate(buf: &mut Vec<u8>, rng: &mut ChaCha8Rng, token_p: f64) -> String {
    let count = match rng.random_range(0..20) {
        0..=11 => 1,
        12..=16 => 2,
        17..=18 => 3,
        _ => 4,
    };
    let mut done = Vec::new();
    for _ in 0..count {
        let token = if rng.random_bool(token_p) { (0..4).find_map(|_| mutate_tokens(buf, rng)) } else { None };
        done.push(token.unwrap_or_else(|| mutate_bytes(buf, rng)));
    }
    done.join("; ")
}

// ---------------------------------------------------------------------------------------------
// Outcomes

/// What one case did, as the reader saw it.
enum Outcome {
    Accepted,
    /// Refused with an error: its class and message.
    Refused(String),
}

/// The error's class: its variant (from `Debug`) and the first words of its message, with the
/// file path and numbers taken out so that the same refusal groups across cases.
fn class<E: Debug + Display>(e: &E, dir: &Path) -> String {
    let debug = format!("{e:?}");
    let variant: String = debug.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
    let msg = e.to_string().replace(&dir.display().to_string(), "");
    // Messages start with `path:line:col:` or `path:`; drop that word.
    let rest = match msg.split_once(": ") {
        Some((head, tail)) if !head.contains(' ') => tail,
        _ => msg.as_str(),
    };
    let words: Vec<&str> = rest.split_whitespace().take(5).collect();
    format!("{variant}: {}", hide_numbers(&words.join(" ")))
}

/// Everything a reader met in one case, besides its outcome: every error message (checked for
/// one non-empty line).
#[derive(Default)]
struct Notes {
    messages: Vec<String>,
}

impl Notes {
    /// Records `e` and returns its outcome.
    fn refuse<E: Debug + Display>(&mut self, e: &E, dir: &Path) -> Outcome {
        self.messages.push(e.to_string());
        Outcome::Refused(class(e, dir))
    }

    fn note<E: Display>(&mut self, e: &E) {
        self.messages.push(e.to_string());
    }
}

// ---------------------------------------------------------------------------------------------
// Panic capture: a quiet hook records the message and location of every panic; the case's own
// `catch_unwind` tells a panic that escaped from one the library caught itself.

static PANICS: AtomicU64 = AtomicU64::new(0);
static LAST_PANIC: Mutex<String> = Mutex::new(String::new());

fn install_quiet_hook() {
    panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(non-string payload)".into());
        let at = info.location().map_or_else(|| "?".into(), |l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
        PANICS.fetch_add(1, Ordering::SeqCst);
        *LAST_PANIC.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = format!("{msg} at {at}");
    }));
}

fn last_panic() -> String {
    LAST_PANIC.lock().unwrap_or_else(std::sync::PoisonError::into_inner).clone()
}

// ---------------------------------------------------------------------------------------------
// Memory: the peak RSS of each case, from /proc (Linux). Writing 5 to clear_refs resets the
// peak, so each case's peak is its own; where that fails the peak's growth is used.

fn proc_kib(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

// ---------------------------------------------------------------------------------------------
// The watchdog: a case that never returns would hang the run silently; this ends it and says
// which case it was.

struct Current {
    what: String,
    since: Instant,
}

fn start_watchdog(current: Arc<Mutex<Option<Current>>>, limit: Duration) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_secs(1));
            let guard = current.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            if let Some(c) = guard.as_ref()
                && c.since.elapsed() > limit
            {
                eprintln!("\nHUNG: {} has run {:.0} s; ending the run", c.what, c.since.elapsed().as_secs_f64());
                std::process::exit(3);
            }
        }
    });
}

// ---------------------------------------------------------------------------------------------
// The readers

/// A fuzzed reader: `prepare` writes case `rng`'s mutated input into its scratch files and
/// describes the mutation; `run` reads it (under `catch_unwind`); `input` is the mutated
/// input, for dumps.
trait Target {
    fn name(&self) -> &'static str;
    fn prepare(&mut self, rng: &mut ChaCha8Rng) -> String;
    fn run(&self, notes: &mut Notes) -> Outcome;
    fn input(&self) -> (String, Vec<u8>);
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `maps/blocks.geojson` through `read_map` and, when it is accepted and not much larger than
/// the seed map, `partition` (the city limits bound it anyway; this keeps the run short).
struct GeoJson {
    seed: Vec<u8>,
    dir: tempfile::TempDir,
    current: Vec<u8>,
    /// Partition only maps whose boundary area is at most this (m²).
    max_area: f64,
    skipped: Arc<AtomicU64>,
}

impl GeoJson {
    fn new(skipped: Arc<AtomicU64>) -> Self {
        let seed = read(&repo().join("maps/blocks.geojson"));
        let dir = tempfile::tempdir().expect("temp dir");
        let map = read_map(&repo().join("maps/blocks.geojson"), None, &MapOptions::default()).expect("shipped map");
        let area = polygon_area(&map.boundary);
        let t = Instant::now();
        let cells = partition(&map).expect("shipped map partitions").cells.len();
        println!(
            "geojson: seed map {} bytes, region {area:.0} m², {cells} cells in {:.0} ms; partition runs up to 16× that area",
            seed.len(),
            t.elapsed().as_secs_f64() * 1e3
        );
        Self { current: seed.clone(), seed, dir, max_area: 16.0 * area, skipped }
    }

    fn path(&self) -> PathBuf {
        self.dir.path().join("blocks.geojson")
    }
}

fn polygon_area(ring: &[glam::DVec2]) -> f64 {
    let n = ring.len();
    (0..n).map(|i| ring[i].perp_dot(ring[(i + 1) % n])).sum::<f64>().abs() / 2.0
}

impl Target for GeoJson {
    fn name(&self) -> &'static str {
        "geojson"
    }

    fn prepare(&mut self, rng: &mut ChaCha8Rng) -> String {
        self.current = self.seed.clone();
        let what = mutate(&mut self.current, rng, 0.8);
        std::fs::write(self.path(), &self.current).expect("write case");
        what
    }

    fn run(&self, notes: &mut Notes) -> Outcome {
        let map = match read_map(&self.path(), None, &MapOptions::default()) {
            Ok(m) => m,
            Err(e) => return notes.refuse(&e, self.dir.path()),
        };
        if polygon_area(&map.boundary) > self.max_area {
            self.skipped.fetch_add(1, Ordering::Relaxed);
            return Outcome::Accepted;
        }
        match partition(&map) {
            Ok(_) => Outcome::Accepted,
            Err(e) => notes.refuse(&e, self.dir.path()),
        }
    }

    fn input(&self) -> (String, Vec<u8>) {
        ("blocks.geojson".into(), self.current.clone())
    }
}

/// The RON data set (`patterns/*.ron`, `templates/*.ron`, the catalogue) through
/// `DataSet::load_dir` on a scratch copy, one file mutated per case; when accepted, every
/// template is instantiated once (`random_input`) so that accepted values meet their users.
struct Data {
    dir: tempfile::TempDir,
    files: Vec<(PathBuf, Vec<u8>)>,
    /// The file mutated in this case (index into `files`) and its mutated bytes.
    current: (usize, Vec<u8>),
}

/// Copies `patterns/` and `templates/` (top-level `.ron` files: what `load_dir` reads) into
/// a scratch directory; returns it and the files' relative paths and bytes.
fn copy_data() -> (tempfile::TempDir, Vec<(PathBuf, Vec<u8>)>) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut files = Vec::new();
    for sub in ["patterns", "templates"] {
        std::fs::create_dir(dir.path().join(sub)).expect("mkdir");
        let mut paths: Vec<PathBuf> = std::fs::read_dir(repo().join(sub))
            .expect("data dir")
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .collect();
        paths.sort();
        for p in paths {
            let rel = PathBuf::from(sub).join(p.file_name().expect("file name"));
            let bytes = read(&p);
            std::fs::write(dir.path().join(&rel), &bytes).expect("copy");
            files.push((rel, bytes));
        }
    }
    (dir, files)
}

impl Data {
    fn new() -> Self {
        let (dir, files) = copy_data();
        DataSet::load_dir(dir.path()).expect("shipped data loads");
        println!("dataset: {} files", files.len());
        Self { dir, current: (0, files[0].1.clone()), files }
    }
}

impl Target for Data {
    fn name(&self) -> &'static str {
        "dataset"
    }

    fn prepare(&mut self, rng: &mut ChaCha8Rng) -> String {
        // Restore the file the last case mutated, then mutate one.
        let (last, _) = self.current;
        std::fs::write(self.dir.path().join(&self.files[last].0), &self.files[last].1).expect("restore");
        let i = rng.random_range(0..self.files.len());
        let mut bytes = self.files[i].1.clone();
        let what = mutate(&mut bytes, rng, 0.8);
        std::fs::write(self.dir.path().join(&self.files[i].0), &bytes).expect("write case");
        self.current = (i, bytes);
        format!("{}: {what}", self.files[i].0.display())
    }

    fn run(&self, notes: &mut Notes) -> Outcome {
        let data = match DataSet::load_dir(self.dir.path()) {
            Ok(d) => d,
            Err(e) => return notes.refuse(&e, self.dir.path()),
        };
        let config = GenerationConfig::default();
        for t in data.templates.values() {
            if let Err(e) = random_input(t, &data, 1, 2, 10.0, &config) {
                notes.note(&e);
            }
        }
        Outcome::Accepted
    }

    fn input(&self) -> (String, Vec<u8>) {
        let (i, bytes) = &self.current;
        (self.files[*i].0.display().to_string().replace('/', "_"), bytes.clone())
    }
}

/// `templates/worlds/endless_street.ron` through `StreetRecipe::load` against the shipped
/// data; when accepted, a layout is built and a block of cells planned.
struct Recipe {
    seed: Vec<u8>,
    data: Arc<DataSet>,
    dir: tempfile::TempDir,
    current: Vec<u8>,
}

impl Recipe {
    fn new() -> Self {
        let seed = read(&repo().join("templates/worlds/endless_street.ron"));
        // The embedded copy: a stable snapshot while others edit the repository's files.
        let data = Arc::new(DataSet::embedded().expect("embedded data loads"));
        Self { current: seed.clone(), seed, data, dir: tempfile::tempdir().expect("temp dir") }
    }

    fn path(&self) -> PathBuf {
        self.dir.path().join("endless_street.ron")
    }
}

impl Target for Recipe {
    fn name(&self) -> &'static str {
        "recipe"
    }

    fn prepare(&mut self, rng: &mut ChaCha8Rng) -> String {
        self.current = self.seed.clone();
        let what = mutate(&mut self.current, rng, 0.8);
        std::fs::write(self.path(), &self.current).expect("write case");
        what
    }

    fn run(&self, notes: &mut Notes) -> Outcome {
        let recipe = match StreetRecipe::load(&self.path(), &self.data) {
            Ok(r) => r,
            Err(e) => return notes.refuse(&e, self.dir.path()),
        };
        match StreetLayout::new(recipe, Arc::clone(&self.data), 1, GenerationConfig::default()) {
            Ok(layout) => {
                for col in -2..10 {
                    for row in 0..layout.rows() {
                        if let Err(e) = layout.plan(CellId { col, row }) {
                            notes.note(&e);
                        }
                    }
                }
            }
            Err(e) => notes.note(&e),
        }
        Outcome::Accepted
    }

    fn input(&self) -> (String, Vec<u8>) {
        ("endless_street.ron".into(), self.current.clone())
    }
}

/// A small library baked once at start, its copy mutated per case: raw file bytes, or (through
/// SQLite, checksums recomputed so that the mutation gets past them) a patch blob, a meta
/// value, a row's columns, or a blob in a file downgraded to the unchecked schema 1. Read with
/// `open_read_only` + `for_each`, every decoded patch checked (`check_patch`, which runs
/// `patch::verify`).
struct Library {
    seed: Vec<u8>,
    dir: tempfile::TempDir,
    current: Vec<u8>,
}

impl Library {
    fn new() -> Self {
        let dir = tempfile::tempdir().expect("temp dir");
        let data = DataSet::embedded().expect("embedded data loads");
        let baked = dir.path().join("baked.db");
        let mut opts = BakeOptions::new("street", 2, 7, 10.0);
        opts.threads = 1;
        let t = Instant::now();
        let summary = bake(&data, &opts, &baked, &|_| {}).expect("bake");
        let seed = read(&baked);
        println!(
            "library: {} street patches baked in {:.1} s, {} bytes",
            summary.count,
            t.elapsed().as_secs_f64(),
            seed.len()
        );
        Self { current: seed.clone(), seed, dir }
    }

    fn path(&self) -> PathBuf {
        self.dir.path().join("case.db")
    }
}

/// The library's meta rows, in the order their checksum covers them (`store::META_KEYS`).
const META_KEYS: [&str; 4] = ["template", "seed", "period", "config"];

/// Overwrites 4 or 8 bytes of a postcard blob with an extreme float: postcard writes floats
/// as plain little-endian, so this reaches `verify` with NaN, infinities and huge values.
fn poke_float(blob: &mut [u8], rng: &mut ChaCha8Rng) -> String {
    let wide = rng.random_bool(0.3);
    let width = if wide { 8 } else { 4 };
    if blob.len() < width {
        return "blob too short to poke".into();
    }
    let at = rng.random_range(0..=blob.len() - width);
    let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e30, -0.0, 3.0e38, 1e-40, 1e6][rng.random_range(0..8)];
    if wide {
        blob[at..at + 8].copy_from_slice(&v.to_le_bytes());
    } else {
        #[allow(clippy::cast_possible_truncation)]
        blob[at..at + 4].copy_from_slice(&(v as f32).to_le_bytes());
    }
    format!("write f{} {v:e} at blob byte {at}", width * 8)
}

fn mutate_blob(blob: &mut Vec<u8>, rng: &mut ChaCha8Rng) -> String {
    if rng.random_bool(0.5) { poke_float(blob, rng) } else { mutate(blob, rng, 0.0) }
}

impl Library {
    /// The SQL-level mutations; errors here are the fuzzer's own (a mutated file the scratch
    /// connection cannot write), reported as such in the description.
    fn mutate_sql(&self, rng: &mut ChaCha8Rng) -> rusqlite::Result<String> {
        let conn = rusqlite::Connection::open(self.path())?;
        let id: i64 = rng.random_range(0..2);
        let row = |conn: &rusqlite::Connection| {
            conn.query_row("SELECT template, key, walkers, data FROM patches WHERE id = ?1", [id], |r| {
                Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, f64>(2)?, r.get::<_, Vec<u8>>(3)?))
            })
        };
        let restamp = |conn: &rusqlite::Connection, t: &str, k: &str, w: f64, d: &[u8]| {
            let crc = i64::from(row_checksum(id, t, k, w, d));
            conn.execute(
                "UPDATE patches SET template = ?2, key = ?3, walkers = ?4, data = ?5, crc = ?6 WHERE id = ?1",
                rusqlite::params![id, t, k, w, d, crc],
            )
        };
        match rng.random_range(0..20) {
            0..=9 => {
                let (t, k, w, mut d) = row(&conn)?;
                let what = mutate_blob(&mut d, rng);
                restamp(&conn, &t, &k, w, &d)?;
                Ok(format!("patch {id} blob, crc restamped: {what}"))
            }
            10..=14 => {
                let key = META_KEYS[rng.random_range(0..4)];
                let value: String = conn.query_row("SELECT value FROM meta WHERE key = ?1", [key], |r| r.get(0))?;
                let mut bytes = value.into_bytes();
                let what = mutate(&mut bytes, rng, 0.8);
                let value = String::from_utf8_lossy(&bytes).into_owned();
                conn.execute("UPDATE meta SET value = ?2 WHERE key = ?1", [key, value.as_str()])?;
                let mut rows = Vec::new();
                for k in META_KEYS {
                    rows.push(conn.query_row("SELECT value FROM meta WHERE key = ?1", [k], |r| r.get::<_, String>(0))?);
                }
                let sum = meta_checksum(META_KEYS.iter().copied().zip(rows.iter().map(String::as_str)));
                conn.execute("UPDATE meta SET value = ?1 WHERE key = 'checksum'", [sum.to_string()])?;
                Ok(format!("meta `{key}`, checksum restamped: {what}"))
            }
            15..=17 => {
                let (mut t, mut k, mut w, d) = row(&conn)?;
                let what = match rng.random_range(0..3) {
                    0 => {
                        let mut b = t.into_bytes();
                        let what = mutate(&mut b, rng, 0.0);
                        t = String::from_utf8_lossy(&b).into_owned();
                        format!("template column: {what}")
                    }
                    1 => {
                        let mut b = k.into_bytes();
                        let what = mutate(&mut b, rng, 0.8);
                        k = String::from_utf8_lossy(&b).into_owned();
                        format!("key column: {what}")
                    }
                    _ => {
                        w = [f64::NAN, f64::INFINITY, -1.0, 1e308, -0.0][rng.random_range(0..5)];
                        format!("walkers column = {w}")
                    }
                };
                restamp(&conn, &t, &k, w, &d)?;
                Ok(format!("patch {id}, crc restamped: {what}"))
            }
            _ => {
                let (_, _, _, mut d) = row(&conn)?;
                let what = mutate_blob(&mut d, rng);
                conn.execute("UPDATE patches SET data = ?2 WHERE id = ?1", rusqlite::params![id, d])?;
                conn.pragma_update(None, "user_version", 1)?;
                Ok(format!("schema downgraded to 1 (unchecked), patch {id} blob: {what}"))
            }
        }
    }
}

impl Target for Library {
    fn name(&self) -> &'static str {
        "library"
    }

    fn prepare(&mut self, rng: &mut ChaCha8Rng) -> String {
        std::fs::write(self.path(), &self.seed).expect("write case");
        let what = if rng.random_bool(0.35) {
            let mut bytes = self.seed.clone();
            let what = mutate(&mut bytes, rng, 0.0);
            std::fs::write(self.path(), &bytes).expect("write case");
            format!("file bytes: {what}")
        } else {
            self.mutate_sql(rng).unwrap_or_else(|e| format!("(scratch SQL failed: {e})"))
        };
        self.current = read(&self.path());
        what
    }

    fn run(&self, notes: &mut Notes) -> Outcome {
        let dir = self.dir.path();
        let store = match LibraryStore::open_read_only(&self.path()) {
            Ok(s) => s,
            Err(e) => return notes.refuse(&e, dir),
        };
        let mut first: Option<Outcome> = None;
        let walk = store.for_each(|_, patch| {
            let refused = match patch {
                Err(e) => Some(notes.refuse(&e, dir)),
                Ok(p) => {
                    let check = check_patch(store.meta(), &p);
                    check.problems.iter().for_each(|u| notes.note(u));
                    check.problems.first().map(|u| Outcome::Refused(format!("Unfit: {}", class_words(u))))
                }
            };
            if first.is_none() {
                first = refused;
            }
        });
        if let Err(e) = walk {
            return notes.refuse(&e, dir);
        }
        first.unwrap_or(Outcome::Accepted)
    }

    fn input(&self) -> (String, Vec<u8>) {
        ("library.db".into(), self.current.clone())
    }
}

/// First words of a problem that has no variant to name.
fn class_words(u: &dyn Display) -> String {
    let s = u.to_string();
    let w: Vec<&str> = s.split_whitespace().take(4).collect();
    hide_numbers(&w.join(" "))
}

/// `text` with every run of digits (and the `.`, `e`, `-` inside numbers) as one `#`, cut to
/// 60 characters: refusals that differ only in a value group together.
fn hide_numbers(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        let in_number = out.ends_with('#') && matches!(c, '.' | 'e' | '-' | '+');
        if c.is_ascii_digit() || in_number {
            if !out.ends_with('#') {
                out.push('#');
            }
        } else {
            out.push(c);
        }
    }
    out.chars().take(60).collect()
}

// ---------------------------------------------------------------------------------------------
// The run

/// A case worth a regression test.
struct Finding {
    case: u64,
    kind: &'static str,
    what: String,
    detail: String,
}

#[derive(Default)]
struct Tally {
    cases: u64,
    accepted: u64,
    refused: u64,
    panics: u64,
    slow: u64,
    max_ms: f64,
    max_rss_mib: f64,
    /// Panics the library caught itself (inside a case that did not panic).
    caught_inside: u64,
    classes: BTreeMap<String, u64>,
    findings: Vec<Finding>,
    /// Messages that are not one non-empty line, by their first words: how many, and the
    /// first case (index, mutation, message).
    bad_messages: BTreeMap<String, (u64, u64, String, String)>,
    bad_message_count: u64,
}

/// The first words of `msg` (the path dropped, numbers hidden, cut after the first quoted
/// name): what groups multi-line messages by the code that wrote them.
fn message_group(msg: &str) -> String {
    let rest = match msg.split_once(": ") {
        Some((head, tail)) if !head.contains(' ') => tail,
        _ => msg,
    };
    let mut words = Vec::new();
    for w in rest.split_whitespace().take(6) {
        words.push(w.split('`').next().unwrap_or(""));
        if w.contains('`') {
            break;
        }
    }
    hide_numbers(&words.join(" "))
}

struct Runner {
    args: Args,
    current: Arc<Mutex<Option<Current>>>,
    dump_dir: PathBuf,
    can_reset_peak: bool,
}

impl Runner {
    fn rng(&self, reader: &str, case: u64) -> ChaCha8Rng {
        let id =
            reader.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3));
        ChaCha8Rng::seed_from_u64(mix(mix(self.args.seed, id), case))
    }

    fn dump(&self, target: &dyn Target, case: u64) -> PathBuf {
        let (name, bytes) = target.input();
        let path = self.dump_dir.join(format!("{}-{case}-{name}", target.name()));
        std::fs::create_dir_all(&self.dump_dir).expect("dump dir");
        std::fs::write(&path, bytes).expect("dump");
        path
    }

    /// Runs one case and adds it to `tally`.
    fn case(&self, target: &mut dyn Target, case: u64, tally: &mut Tally) {
        let what = target.prepare(&mut self.rng(target.name(), case));
        *self.current.lock().expect("watchdog lock") =
            Some(Current { what: format!("{} case {case} ({what})", target.name()), since: Instant::now() });
        let panics_before = PANICS.load(Ordering::SeqCst);
        let rss_before = if self.can_reset_peak { reset_peak().then(|| proc_kib("VmRSS:")).flatten() } else { None };
        let hwm_before = proc_kib("VmHWM:");
        let mut notes = Notes::default();
        let t = Instant::now();
        let result = panic::catch_unwind(AssertUnwindSafe(|| target.run(&mut notes)));
        let ms = t.elapsed().as_secs_f64() * 1e3;
        *self.current.lock().expect("watchdog lock") = None;
        let rss_mib = match (rss_before.or(hwm_before), proc_kib("VmHWM:")) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 / 1024.0,
            _ => 0.0,
        };

        tally.cases += 1;
        tally.max_ms = tally.max_ms.max(ms);
        tally.max_rss_mib = tally.max_rss_mib.max(rss_mib);
        let inner = PANICS.load(Ordering::SeqCst) - panics_before;
        let returned = result.is_ok();
        match result {
            Ok(Outcome::Accepted) => tally.accepted += 1,
            Ok(Outcome::Refused(c)) => {
                tally.refused += 1;
                *tally.classes.entry(c).or_default() += 1;
            }
            Err(_) => {
                tally.panics += 1;
                let file = self.dump(target, case);
                let detail = format!("{} (input: {})", last_panic(), file.display());
                tally.findings.push(Finding { case, kind: "panic", what: what.clone(), detail });
            }
        }
        if returned && inner > 0 {
            tally.caught_inside += 1;
        }
        if ms > self.args.slow_ms as f64 || rss_mib > 1024.0 {
            tally.slow += 1;
            let file = self.dump(target, case);
            let detail = format!("{ms:.0} ms, peak RSS +{rss_mib:.0} MiB (input: {})", file.display());
            tally.findings.push(Finding { case, kind: "slow", what: what.clone(), detail });
        }
        for m in notes.messages {
            if m.trim().is_empty() || m.contains('\n') || m.contains('\r') {
                tally.bad_message_count += 1;
                let group = message_group(&m);
                tally.bad_messages.entry(group).or_insert_with(|| (0, case, what.clone(), m)).0 += 1;
            }
        }
        if self.args.dump && self.args.case.is_some() {
            println!("case {case}: {what}\n  input written to {}", self.dump(target, case).display());
        }
    }

    fn reader(&self, target: &mut dyn Target) -> Tally {
        let mut tally = Tally::default();
        let cases: Vec<u64> = match self.args.case {
            Some(c) => vec![c],
            None => (0..self.args.cases).collect(),
        };
        let started = Instant::now();
        for (k, &case) in cases.iter().enumerate() {
            self.case(target, case, &mut tally);
            if (k + 1) % 1000 == 0 {
                println!(
                    "  {} {}/{}: {} panics, {:.0} s",
                    target.name(),
                    k + 1,
                    cases.len(),
                    tally.panics,
                    started.elapsed().as_secs_f64()
                );
            }
        }
        tally
    }
}

fn print_table(rows: &[(&str, Tally, f64)]) {
    println!(
        "\n{:<8} {:>7} {:>8} {:>8} {:>6} {:>5} {:>8} {:>8} {:>7}",
        "reader", "cases", "accepted", "refused", "panics", "slow", "max ms", "peak MiB", "total s"
    );
    for (name, t, secs) in rows {
        println!(
            "{name:<8} {:>7} {:>8} {:>8} {:>6} {:>5} {:>8.1} {:>8.1} {:>7.1}",
            t.cases, t.accepted, t.refused, t.panics, t.slow, t.max_ms, t.max_rss_mib, secs
        );
    }
}

fn print_details(name: &str, t: &Tally) {
    println!("\n== {name}: {} distinct refusals (variant: first words)", t.classes.len());
    let mut classes: Vec<(&String, &u64)> = t.classes.iter().collect();
    classes.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (c, n) in classes.iter().take(25) {
        println!("  {n:>6}  {c}");
    }
    if classes.len() > 25 {
        println!("  … and {} more", classes.len() - 25);
    }
    if t.caught_inside > 0 {
        println!(
            "  {} cases panicked inside the library and were caught there (not counted as panics)",
            t.caught_inside
        );
    }
    println!("  error messages not one non-empty line: {}", t.bad_message_count);
    for (group, (n, case, what, m)) in &t.bad_messages {
        println!("    {n:>5} × `{group}…`; first: case {case}\n          mutation: {what}\n          message: {m:?}");
    }
    for kind in ["panic", "slow"] {
        for f in t.findings.iter().filter(|f| f.kind == kind).take(5) {
            println!("  {} {name} case {}: {}\n      mutation: {}", f.kind.to_uppercase(), f.case, f.detail, f.what);
        }
    }
}

fn main() {
    let args = parse_args();
    install_quiet_hook();
    let current = Arc::new(Mutex::new(None));
    start_watchdog(Arc::clone(&current), Duration::from_secs(args.hang_s));
    let dump_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("fuzz_inputs");
    let can_reset_peak = reset_peak();
    let skipped = Arc::new(AtomicU64::new(0));
    let runner = Runner { args, current, dump_dir, can_reset_peak };
    println!(
        "fuzz_inputs: {} cases per reader, seed {}, slow > {} ms, peak RSS per case {}",
        runner.args.case.map_or(runner.args.cases, |_| 1),
        runner.args.seed,
        runner.args.slow_ms,
        if can_reset_peak { "measured (clear_refs)" } else { "approximated (VmHWM growth)" }
    );

    let mut rows = Vec::new();
    for name in runner.args.readers.clone() {
        let mut target: Box<dyn Target> = match name.as_str() {
            "geojson" => Box::new(GeoJson::new(Arc::clone(&skipped))),
            "dataset" => Box::new(Data::new()),
            "recipe" => Box::new(Recipe::new()),
            _ => Box::new(Library::new()),
        };
        let t = Instant::now();
        let tally = runner.reader(target.as_mut());
        rows.push((target.name(), tally, t.elapsed().as_secs_f64()));
    }
    for (name, t, _) in &rows {
        print_details(name, t);
    }
    let skipped = skipped.load(Ordering::Relaxed);
    if skipped > 0 {
        println!("\ngeojson: {skipped} accepted maps over 16× the seed's area were not partitioned");
    }
    print_table(&rows);
    let panics: u64 = rows.iter().map(|(_, t, _)| t.panics).sum();
    if panics > 0 {
        println!("\n{panics} panics found");
        std::process::exit(1);
    }
}
