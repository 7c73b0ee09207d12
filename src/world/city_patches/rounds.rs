//! What the generation rounds carry from one to the next, and what a failed cell steps down.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use super::edges::{door_for, edge_id};
use super::options::CityStats;
use crate::patch::{GenerateError, Patch};
use crate::world::city::{Cell, CellEdge};
use crate::world::city_journal::EdgeId;
use crate::world::error::WorldError;

/// What the generation rounds carry from one to the next.
pub(super) struct Rounds {
    /// Edges given the empty pattern.
    pub(super) emptied: BTreeSet<EdgeId>,
    /// Edges stepped down their [`pattern_ladder`]: how many rungs (absent: none).
    pub(super) lowered: BTreeMap<EdgeId, u8>,
    /// Façades given a door so that a dead end has a way out: by [`balance_flows`], and by a
    /// failing cell with nothing else left to give way ([`Rounds::add_door`]).
    pub(super) doors: BTreeSet<EdgeId>,
    /// Per cell, its patch once generated (taken back when a neighbour's edge steps down).
    pub(super) patches: Vec<Option<Arc<Patch>>>,
    /// Cells to generate in the next round.
    pub(super) todo: BTreeSet<usize>,
    /// Cells to generate without objects.
    pub(super) bare_cells: BTreeSet<usize>,
}

/// An edge's ladder given the doors: how many patterns long, and whether it is a corridor's
/// through-route.
pub(super) type Ladder<'a> = dyn Fn(EdgeId, &BTreeSet<EdgeId>) -> (usize, bool) + 'a;

/// The edges' state a round generated with: the emptied edges and the lowered ones.
pub(super) type RoundEdges = (BTreeSet<EdgeId>, BTreeMap<EdgeId, u8>);

impl Rounds {
    /// Gives cell `i` a door ([`door_for`]): a dead end's walkers then come out of a building.
    /// False when no façade can take one.
    fn add_door(&mut self, i: usize, c: &Cell, ladder: &Ladder<'_>) -> bool {
        let door = door_for(i, c, |id| ladder(id, &self.doors).0 == 0 && !self.emptied.contains(&id));
        door.is_some_and(|id| self.doors.insert(id))
    }

    /// Edge `id`'s state: emptied, and rungs lowered.
    fn state(&self, id: &EdgeId) -> (bool, u8) {
        (self.emptied.contains(id), self.lowered.get(id).copied().unwrap_or(0))
    }

    /// Steps edge `id` (of cell `i`, across `across`) one rung down its ladder of `rungs`
    /// patterns, or empties it past the last; takes back the patch across it. False when it
    /// was empty already (emptied, or a façade without a door: no rungs).
    fn step_down(&mut self, id: EdgeId, across: &CellEdge, rungs: usize, stats: &mut CityStats) -> bool {
        if rungs == 0 || self.emptied.contains(&id) {
            return false;
        }
        let level = self.lowered.entry(id).or_insert(0);
        if usize::from(*level) + 1 < rungs {
            *level += 1;
            stats.edges_lowered += 1;
        } else {
            self.lowered.remove(&id);
            self.emptied.insert(id);
            stats.edges_emptied += 1;
        }
        if let CellEdge::Shared { cell, .. } = *across {
            self.patches[cell] = None;
            self.todo.insert(cell);
        }
        true
    }

    /// After cell `i` failed with `source`: steps the edges the failure names down their
    /// ladders (`ladder(id)`: how many patterns long, and whether it is a corridor's
    /// through-route) — or, when they are empty already, the rest; or, with nothing left to
    /// empty, drops the cell's objects — queueing the cell and the neighbours whose edges
    /// changed. A through-route edge on its last rung is emptied only when the cell has no
    /// other edge left to step down (the doors given as a way out aside), its objects are gone
    /// and no façade can take a door. A cell that fails even empty and bare is an error.
    pub(super) fn retry(
        &mut self,
        i: usize,
        c: &Cell,
        source: &GenerateError,
        round: &RoundEdges,
        ladder: &Ladder<'_>,
        stats: &mut CityStats,
    ) -> Result<(), WorldError> {
        // The faces the failure names, where it names some (a crossing too close
        // to an acute corner, two crossings meeting, a face with no way out, the face most
        // crossed by walkers still in conflict); every face otherwise.
        let named: Vec<usize> = match source {
            GenerateError::CrossingLeavesPatch { face, .. } | GenerateError::NoWayOut { face, .. } => {
                vec![*face]
            }
            GenerateError::CrossingsCollide { a, b, .. } => vec![a.0, b.0],
            GenerateError::InfeasibleTrajectory { face_in, face_out, .. } => vec![*face_in, *face_out],
            // The face most crossed by the walkers still in conflict, of those not empty yet
            // (emptying every face cut four or five routes for one conflict).
            GenerateError::Unresolved { faces, .. }
                if let Some(&f) = faces
                    .iter()
                    .find(|&&f| f < c.edges.len() && !self.emptied.contains(&edge_id(i, f, &c.edges[f]))) =>
            {
                vec![f]
            }
            _ => (0..c.edges.len()).collect(),
        };
        let named: Vec<(usize, EdgeId)> =
            named.into_iter().filter(|&e| e < c.edges.len()).map(|e| (e, edge_id(i, e, &c.edges[e]))).collect();
        let then = |id: &EdgeId| (round.0.contains(id), round.1.get(id).copied().unwrap_or(0));
        if named.iter().any(|(_, id)| self.state(id) != then(id)) {
            // A neighbour changed a named edge this round: try again with that.
            self.todo.insert(i);
            return Ok(());
        }
        let carried: Vec<(usize, EdgeId)> =
            named.into_iter().filter(|(_, id)| !self.emptied.contains(id) && ladder(*id, &self.doors).0 > 0).collect();
        // A through-route on its last rung keeps it while another edge can give way.
        let last_lane = |rounds: &Self, id: &EdgeId| {
            let (rungs, lane) = ladder(*id, &rounds.doors);
            lane && usize::from(rounds.state(id).1) + 1 >= rungs
        };
        let others: Vec<(usize, EdgeId)> = (0..c.edges.len())
            .map(|e| (e, edge_id(i, e, &c.edges[e])))
            .filter(|(_, id)| {
                // Not a door given as a dead end's way out: it would only be given again.
                !self.doors.contains(id)
                    && !self.emptied.contains(id)
                    && ladder(*id, &self.doors).0 > 0
                    && !last_lane(self, id)
            })
            .collect();
        if carried.is_empty() {
            let mut changed = false;
            // The named faces are empty already: step the rest down (through-routes on their
            // last rung only when nothing else is left).
            for &(e, id) in &others {
                changed |= self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
            }
            // Then the objects; then a door (a dead end's way out); then the through-routes.
            if !changed && !self.bare_cells.insert(i) && !self.add_door(i, c, ladder) {
                for (e, a) in c.edges.iter().enumerate() {
                    let id = edge_id(i, e, a);
                    changed |= self.step_down(id, a, ladder(id, &self.doors).0, stats);
                }
                if !changed {
                    // Nothing left to empty, and the objects are gone already.
                    return Err(WorldError::Recipe(format!("city cell {i} cannot hold even an empty patch: {source}")));
                }
            }
            self.todo.insert(i);
            return Ok(());
        }
        let (lanes, rest): (Vec<_>, Vec<_>) = carried.into_iter().partition(|(_, id)| last_lane(self, id));
        for &(e, id) in &rest {
            self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
        }
        // Through-routes on their last rung: the cell's other edges give way first, then its
        // objects; only then are they emptied.
        if !lanes.is_empty() && rest.is_empty() {
            if !others.is_empty() {
                for &(f, other) in &others {
                    self.step_down(other, &c.edges[f], ladder(other, &self.doors).0, stats);
                }
            } else if !self.bare_cells.insert(i) && !self.add_door(i, c, ladder) {
                for (e, id) in lanes {
                    self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
                }
            }
        }
        self.todo.insert(i);
        Ok(())
    }
}
