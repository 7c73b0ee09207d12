//! Library keys: what a patch (or the input it will be generated from) is looked up by.

use crate::patch::{Patch, PatchInput};
use crate::pattern::Pattern;

/// The library key of a patch: its template and, face by face (portals last), the pattern
/// id with `+` for the canonical direction or `-` for reversed, e.g.
/// `street|street_random#3+|lanes_two_way#1-|…`. Patches with the same key are
/// interchangeable in a world.
#[must_use]
pub fn patch_key(patch: &Patch) -> String {
    key_of(&patch.template, patch.faces.iter().map(|f| (&f.pattern, f.reversed)))
}

/// The key [`patch_key`] gives the patch that `template` generates from `input`, known
/// before generating it (a world asks its library by this key).
#[must_use]
pub fn input_key(template: &str, input: &PatchInput) -> String {
    key_of(template, input.faces.iter().map(|(p, r)| (p, *r)).chain(input.portals.iter().map(|p| (p, false))))
}

fn key_of<'a>(template: &str, faces: impl Iterator<Item = (&'a Pattern, bool)>) -> String {
    let mut key = template.to_owned();
    for (pattern, reversed) in faces {
        key.push('|');
        key.push_str(&pattern.id());
        key.push(if reversed { '-' } else { '+' });
    }
    key
}
