//! The CRC-32 checksums of patch rows and of the meta rows.

/// CRC-32 (IEEE) of one patch row: its id, template, key, walkers (bit pattern) and blob, the
/// texts length-prefixed so that no two rows hash the same bytes. CRC-32 rather than a 64-bit
/// hash: it is made for damage, not adversaries — it catches every single and double bit
/// error and every burst of up to 32 flipped bits, which no general-purpose hash guarantees,
/// and misses other damage with odds of 2⁻³² — and `crc32fast` is already built (for PNG).
#[must_use]
pub fn row_checksum(id: i64, template: &str, key: &str, walkers: f64, data: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&id.to_le_bytes());
    for text in [template, key] {
        h.update(&(text.len() as u64).to_le_bytes());
        h.update(text.as_bytes());
    }
    h.update(&walkers.to_bits().to_le_bytes());
    h.update(data);
    h.finalize()
}

/// CRC-32 of the meta rows (key and value, length-prefixed, in the order given), stored as
/// the decimal text of meta `checksum`.
#[must_use]
pub fn meta_checksum<'a>(rows: impl IntoIterator<Item = (&'a str, &'a str)>) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for (key, value) in rows {
        for text in [key, value] {
            h.update(&(text.len() as u64).to_le_bytes());
            h.update(text.as_bytes());
        }
    }
    h.finalize()
}
