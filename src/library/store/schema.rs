//! The library file's layout: its version, application id, meta keys and tables.

/// Version of the file layout this build writes; it reads this and every older one.
/// 2: per-patch and meta checksums. 1: no checksums (read unchecked).
pub const SCHEMA_VERSION: i32 = 2;

/// The first schema whose rows carry checksums.
pub(super) const CHECKED_SCHEMA: i32 = 2;

/// SQLite `application_id` of crowdpatch libraries ("CPLB"; declared with the others in
/// [`crate::output`]).
pub use crate::output::LIBRARY_APPLICATION_ID as APPLICATION_ID;

/// The meta keys every library holds (schema 2 adds [`META_CHECKSUM`]).
pub(super) const META_KEYS: [&str; 4] = ["template", "seed", "period", "config"];

/// The meta key holding the checksum of the other meta rows (schema 2 on).
pub(super) const META_CHECKSUM: &str = "checksum";

/// The meta key of a shard file (`I/N of COUNT`), absent in a whole library; covered by the
/// checksum when present.
pub(super) const META_SHARD: &str = "shard";

pub(super) const SCHEMA: &str = "
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE patches (
        id INTEGER PRIMARY KEY,
        template TEXT NOT NULL,
        key TEXT NOT NULL,
        walkers REAL NOT NULL,
        data BLOB NOT NULL,
        crc INTEGER NOT NULL
    );
    CREATE INDEX patches_key ON patches (key);
";
