//! What an offline city build has done so far, kept beside its output (`city.db.journal`), so
//! that a build that is killed resumes where it stopped: the state at the start of the
//! current generation round (the edges emptied, the cells without objects, the cells the round
//! makes, the counts) and every patch made, with the round that made it. One SQLite file,
//! written in a transaction per round start and per chunk of cells: a kill loses at most the
//! chunk in flight. A resumed build makes the city the build that was not killed makes, cell
//! for cell: the rounds are the same, and a patch is a pure function of its cell's input (only
//! the count of patches served from the reuse library is of the resumed run alone). A journal of other inputs
//! (another map, seed, option or build) is started over.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rusqlite::{Connection, OptionalExtension, params};

use super::city_store::CityStoreError;
use crate::patch::Patch;

/// SQLite `application_id` of a city build's journal ("CPCJ").
pub const JOURNAL_APPLICATION_ID: i32 = 0x4350_434a;

const SCHEMA: &str = "
    CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE IF NOT EXISTS state (
        id INTEGER PRIMARY KEY CHECK (id = 1),
        round INTEGER NOT NULL,
        emptied BLOB NOT NULL,
        lowered BLOB NOT NULL,
        doors BLOB NOT NULL,
        bare BLOB NOT NULL,
        todo BLOB NOT NULL,
        stats TEXT NOT NULL
    );
    CREATE TABLE IF NOT EXISTS done (cell INTEGER PRIMARY KEY, round INTEGER NOT NULL, data BLOB NOT NULL);
";

/// An edge of the city: the lower (cell, edge) of its sides.
pub(crate) type EdgeId = (usize, usize);

/// The state at the start of a round, as saved.
pub(crate) struct RoundStart {
    pub(crate) round: usize,
    pub(crate) emptied: BTreeSet<EdgeId>,
    pub(crate) lowered: BTreeMap<EdgeId, u8>,
    pub(crate) doors: BTreeSet<EdgeId>,
    pub(crate) bare: BTreeSet<usize>,
    pub(crate) todo: BTreeSet<usize>,
    pub(crate) stats: super::city_patches::options::CityStats,
}

/// What a journal held when it was opened: the round to resume, the patches made before it
/// (cell, patch), and those its interrupted round had made already.
pub(crate) struct Resume {
    pub(crate) start: RoundStart,
    pub(crate) held: Vec<(usize, Arc<Patch>)>,
    pub(crate) this_round: Vec<(usize, Arc<Patch>)>,
}

/// The `state` row as stored: round, emptied and lowered edges, doors, bare cells, the round's cells,
/// counts.
type StateRow = (i64, Vec<u8>, Vec<u8>, Vec<u8>, Vec<u8>, Vec<u8>, String);

/// An open journal.
#[derive(Debug)]
pub struct CityJournal {
    path: PathBuf,
    conn: Connection,
    round: usize,
}

impl CityJournal {
    /// The journal of the build of `out`: `out` with `.journal` appended.
    #[must_use]
    pub fn path_for(out: &Path) -> PathBuf {
        let mut name = out.as_os_str().to_owned();
        name.push(".journal");
        PathBuf::from(name)
    }

    /// Opens the journal at `path` for a build whose inputs hash to `identity`; what it holds
    /// is resumed only when it was written for the same identity (else it is started over).
    ///
    /// # Errors
    /// SQLite could not open, read or write the file, or it is another kind of database.
    pub(crate) fn open(path: &Path, identity: &str) -> Result<(Self, Option<Resume>), CityStoreError> {
        let sql = |source| CityStoreError::Sql { path: path.to_owned(), source };
        let corrupt = |why: String| CityStoreError::Corrupt { path: path.to_owned(), why };
        let conn = Connection::open(path).map_err(sql)?;
        let app: i32 = conn.query_row("PRAGMA application_id", [], |r| r.get(0)).map_err(sql)?;
        let tables: i64 = conn.query_row("SELECT count(*) FROM sqlite_master", [], |r| r.get(0)).map_err(sql)?;
        if tables > 0 && app != JOURNAL_APPLICATION_ID {
            return Err(CityStoreError::Foreign { path: path.to_owned(), found: app });
        }
        conn.pragma_update(None, "application_id", JOURNAL_APPLICATION_ID).map_err(sql)?;
        conn.execute_batch(SCHEMA).map_err(sql)?;
        let theirs: Option<String> = conn
            .query_row("SELECT value FROM meta WHERE key = 'identity'", [], |r| r.get(0))
            .optional()
            .map_err(sql)?;
        let mut journal = Self { path: path.to_owned(), conn, round: 0 };
        if theirs.as_deref() != Some(identity) {
            journal.reset(identity)?;
            return Ok((journal, None));
        }
        let row: Option<StateRow> = journal
            .conn
            .query_row("SELECT round, emptied, lowered, doors, bare, todo, stats FROM state WHERE id = 1", [], |r| {
                Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?, r.get(6)?))
            })
            .optional()
            .map_err(sql)?;
        let Some((round, emptied, lowered, doors, bare, todo, stats)) = row else { return Ok((journal, None)) };
        let decode = |what: &str, e: postcard::Error| corrupt(format!("{what}: {e}"));
        let start = RoundStart {
            round: round as usize,
            emptied: postcard::from_bytes(&emptied).map_err(|e| decode("emptied edges", e))?,
            lowered: postcard::from_bytes(&lowered).map_err(|e| decode("lowered edges", e))?,
            doors: postcard::from_bytes(&doors).map_err(|e| decode("doors", e))?,
            bare: postcard::from_bytes(&bare).map_err(|e| decode("bare cells", e))?,
            todo: postcard::from_bytes(&todo).map_err(|e| decode("round cells", e))?,
            stats: serde_json::from_str(&stats).map_err(|e| corrupt(format!("counts: {e}")))?,
        };
        let (mut held, mut this_round) = (Vec::new(), Vec::new());
        {
            let mut q = journal.conn.prepare("SELECT cell, round, data FROM done ORDER BY cell").map_err(sql)?;
            let rows = q
                .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, i64>(1)?, r.get::<_, Vec<u8>>(2)?)))
                .map_err(sql)?;
            for row in rows {
                let (cell, made_in, data) = row.map_err(sql)?;
                let patch: Patch = postcard::from_bytes(&data).map_err(|e| decode(&format!("cell {cell}"), e))?;
                let entry = (cell as usize, Arc::new(patch));
                if made_in as usize == start.round { this_round.push(entry) } else { held.push(entry) }
            }
        }
        journal.round = start.round;
        Ok((journal, Some(Resume { start, held, this_round })))
    }

    fn reset(&mut self, identity: &str) -> Result<(), CityStoreError> {
        let sql = |source| CityStoreError::Sql { path: self.path.clone(), source };
        let tx = self.conn.transaction().map_err(sql)?;
        // Made again, not emptied: a journal of an older build may have another layout.
        tx.execute_batch("DROP TABLE IF EXISTS meta; DROP TABLE IF EXISTS state; DROP TABLE IF EXISTS done;")
            .map_err(sql)?;
        tx.execute_batch(SCHEMA).map_err(sql)?;
        tx.execute("INSERT INTO meta (key, value) VALUES ('identity', ?1)", params![identity]).map_err(sql)?;
        tx.commit().map_err(sql)
    }

    /// Saves the start of round `round`; `taken_back` are the cells whose patch a failure
    /// took back (their rows go).
    pub(crate) fn round_start(&mut self, start: &RoundStart, taken_back: &[usize]) -> Result<(), CityStoreError> {
        let path = self.path.clone();
        let sql = |source| CityStoreError::Sql { path: path.clone(), source };
        let encode = |e: postcard::Error| CityStoreError::Corrupt { path: path.clone(), why: e.to_string() };
        let emptied = postcard::to_stdvec(&start.emptied).map_err(encode)?;
        let lowered = postcard::to_stdvec(&start.lowered).map_err(encode)?;
        let doors = postcard::to_stdvec(&start.doors).map_err(encode)?;
        let bare = postcard::to_stdvec(&start.bare).map_err(encode)?;
        let todo = postcard::to_stdvec(&start.todo).map_err(encode)?;
        let stats = serde_json::to_string(&start.stats)
            .map_err(|e| CityStoreError::Corrupt { path: path.clone(), why: e.to_string() })?;
        let tx = self.conn.transaction().map_err(sql)?;
        for cell in taken_back {
            tx.execute("DELETE FROM done WHERE cell = ?1", params![*cell as i64]).map_err(sql)?;
        }
        tx.execute(
            "INSERT OR REPLACE INTO state (id, round, emptied, lowered, doors, bare, todo, stats) \
             VALUES (1, ?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![start.round as i64, emptied, lowered, doors, bare, todo, stats],
        )
        .map_err(sql)?;
        tx.commit().map_err(sql)?;
        self.round = start.round;
        Ok(())
    }

    /// Saves the patches a chunk of the current round made.
    pub(crate) fn made(&mut self, patches: &[(usize, &Patch)]) -> Result<(), CityStoreError> {
        let path = self.path.clone();
        let sql = |source| CityStoreError::Sql { path: path.clone(), source };
        let tx = self.conn.transaction().map_err(sql)?;
        for (cell, patch) in patches {
            let data = postcard::to_stdvec(patch)
                .map_err(|e| CityStoreError::Corrupt { path: path.clone(), why: e.to_string() })?;
            tx.execute(
                "INSERT OR REPLACE INTO done (cell, round, data) VALUES (?1, ?2, ?3)",
                params![*cell as i64, self.round as i64, data],
            )
            .map_err(sql)?;
        }
        tx.commit().map_err(sql)
    }

    /// Closes the journal (everything is saved already); returns its path.
    #[must_use]
    pub fn close(self) -> PathBuf {
        self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start(round: usize) -> RoundStart {
        RoundStart {
            round,
            emptied: [(0, 1), (2, 3)].into_iter().collect(),
            lowered: [((4, 0), 1)].into_iter().collect(),
            doors: [(5, 2)].into_iter().collect(),
            bare: [4].into_iter().collect(),
            todo: [1, 5].into_iter().collect(),
            stats: super::super::city_patches::options::CityStats {
                rounds: round - 1,
                edges_emptied: 2,
                ..Default::default()
            },
        }
    }

    /// What was saved comes back for the same inputs; a journal of other inputs starts over,
    /// and a file of another kind is refused.
    #[test]
    fn a_journal_resumes_only_the_build_it_was_written_for() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("city.db.journal");
        let data = crate::template::DataSet::embedded().unwrap();
        let template = &data.templates["street"];
        let config = crate::patch::GenerationConfig::default();
        let patch = (0..8)
            .find_map(|seed| {
                let input = crate::library::random_input(template, &data, 3, seed, 10.0, &config).ok()?;
                crate::patch::generate(&input, template, &data, &config).ok()
            })
            .expect("a street patch generates");
        {
            let (mut j, resume) = CityJournal::open(&path, "inputs-a").unwrap();
            assert!(resume.is_none());
            j.round_start(&start(1), &[]).unwrap();
            j.made(&[(0, &patch), (3, &patch)]).unwrap();
            j.round_start(&start(2), &[3]).unwrap();
            j.made(&[(5, &patch)]).unwrap();
        }
        let (_, resume) = CityJournal::open(&path, "inputs-a").unwrap();
        let r = resume.expect("the same inputs resume");
        assert_eq!(r.start.round, 2);
        assert_eq!(r.start.emptied, start(2).emptied);
        assert_eq!(r.start.lowered, start(2).lowered);
        assert_eq!(r.start.doors, start(2).doors);
        assert_eq!(r.start.stats.rounds, 1);
        let cells = |v: &[(usize, Arc<Patch>)]| v.iter().map(|(i, _)| *i).collect::<Vec<_>>();
        assert_eq!(cells(&r.held), vec![0], "cell 3 was taken back at round 2's start");
        assert_eq!(cells(&r.this_round), vec![5]);
        assert!(*r.held[0].1 == patch);
        let (_, resume) = CityJournal::open(&path, "inputs-b").unwrap();
        assert!(resume.is_none(), "other inputs start over");
        let (_, resume) = CityJournal::open(&path, "inputs-a").unwrap();
        assert!(resume.is_none(), "starting over cleared it");
        let other = dir.path().join("other.db");
        let c = Connection::open(&other).unwrap();
        c.execute_batch("PRAGMA application_id = 7; CREATE TABLE t (x);").unwrap();
        drop(c);
        assert!(matches!(CityJournal::open(&other, "x"), Err(CityStoreError::Foreign { .. })));
    }
}
