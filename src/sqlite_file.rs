//! Opening a crowdpatch SQLite file to read it: the steps every store takes before it reads a
//! row — open without creating, read the header (`application_id`, `user_version`), ask
//! SQLite's `quick_check` — shared by the patch library, the asset database, the built city
//! and the street's patch cache. Each store keeps its own typed error and decides what a
//! header means; these functions only report what SQLite said.

use std::path::Path;

use rusqlite::{Connection, OpenFlags};

/// The two header fields crowdpatch databases carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// `PRAGMA application_id`: which kind of crowdpatch file (see [`crate::output::FileKind`]).
    pub application_id: i32,
    /// `PRAGMA user_version`: the schema version.
    pub user_version: i32,
}

/// Opens `path` read-only; never creates a file.
///
/// # Errors
/// What SQLite says (a missing file, no permission, …).
pub fn open_read_only(path: &Path) -> rusqlite::Result<Connection> {
    Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
}

/// The file's header. The first read of a file: a file that is not SQLite fails here
/// (`NotADatabase`).
///
/// # Errors
/// What SQLite says.
pub fn header(conn: &Connection) -> rusqlite::Result<Header> {
    Ok(Header {
        application_id: conn.pragma_query_value(None, "application_id", |r| r.get(0))?,
        user_version: conn.pragma_query_value(None, "user_version", |r| r.get(0))?,
    })
}

/// SQLite's `quick_check`: `None` when the file is intact, else its first three findings on
/// one line (SQLite writes them over several).
///
/// # Errors
/// What SQLite says when it cannot run the check.
pub fn quick_check(conn: &Connection) -> rusqlite::Result<Option<String>> {
    let mut findings = Vec::new();
    conn.pragma_query(None, "quick_check", |r| {
        findings.push(r.get::<_, String>(0)?);
        Ok(())
    })?;
    if findings == ["ok"] {
        return Ok(None);
    }
    findings.truncate(3);
    let one_line: Vec<String> = findings.iter().map(|f| f.split_whitespace().collect::<Vec<_>>().join(" ")).collect();
    Ok(Some(one_line.join("; ")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fresh_database_has_its_header_and_is_intact_and_a_damaged_one_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.db");
        assert!(open_read_only(&path).is_err(), "opening never creates a file");
        {
            let conn = Connection::open(&path).unwrap();
            conn.execute_batch("PRAGMA application_id = 1129333314; PRAGMA user_version = 3;").unwrap();
            conn.execute_batch("CREATE TABLE t (x BLOB)").unwrap();
            for _ in 0..100 {
                conn.execute("INSERT INTO t VALUES (randomblob(500))", []).unwrap();
            }
        }
        let conn = open_read_only(&path).unwrap();
        assert_eq!(header(&conn).unwrap(), Header { application_id: 1_129_333_314, user_version: 3 });
        assert_eq!(quick_check(&conn).unwrap(), None);
        drop(conn);
        // Scribble over the start of the cell content area in a leaf page's header (page 5):
        // SQLite still reads the file, and quick_check finds the damage (over two lines).
        let mut bytes = std::fs::read(&path).unwrap();
        let page5 = 4 * 4096;
        bytes[page5 + 5..page5 + 7].fill(0xA5);
        std::fs::write(&path, &bytes).unwrap();
        let conn = open_read_only(&path).unwrap();
        let findings = quick_check(&conn).unwrap().expect("a damaged page is found");
        assert!(!findings.contains('\n'), "{findings}");
        std::fs::write(&path, b"not a database at all, not even close to one; padding padding padding padding")
            .unwrap();
        assert!(header(&open_read_only(&path).unwrap()).is_err());
    }
}
