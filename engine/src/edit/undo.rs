//! The undo/redo log of brush strokes. A stroke's record holds only the
//! vertices it moved in one selection's deformable mesh: for each, its index
//! and its position before and after the stroke, so undo and redo write the
//! exact f32 bits back (no arithmetic is done on positions). How many strokes
//! the log keeps is set by a memory budget, not a count: a push evicts the
//! oldest strokes while the log is over budget, and says so.

use std::collections::VecDeque;
use std::mem::size_of;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UndoError {
    #[error(
        "stroke on selection {selection}: vertex index {index} is out of range; \
         expected an index below the buffer's {vertex_count} vertices"
    )]
    IndexOutOfRange { selection: u32, index: u32, vertex_count: usize },

    #[error(
        "stroke on selection {selection}: the buffers before and after the stroke have {before} and {after} \
         vertices; expected the same count"
    )]
    LengthMismatch { selection: u32, before: usize, after: usize },

    #[error("stroke on selection {selection}: the buffer has {count} vertices; expected at most 2^32 (u32 indices)")]
    TooManyVertices { selection: u32, count: usize },
}

/// What one stroke changed in one selection's deformable mesh. Entries are
/// sorted by vertex index, one per vertex, and only vertices whose position
/// actually changed (bitwise) are kept.
#[derive(Clone, Debug, PartialEq)]
pub struct StrokeRecord {
    selection: u32,
    indices: Vec<u32>,
    old: Vec<[f32; 3]>,
    new: Vec<[f32; 3]>,
}

/// Bitwise equality: -0.0 and 0.0 differ, as they do in the GPU's buffer.
fn same_bits(a: [f32; 3], b: [f32; 3]) -> bool {
    a.map(f32::to_bits) == b.map(f32::to_bits)
}

impl StrokeRecord {
    /// From the moves the brush made, `(vertex index, old position, new
    /// position)`, in the order it made them. A vertex moved more than once
    /// (by several poses of the stroke) keeps the old position of its first
    /// move, so undo restores the state before the stroke, and the new
    /// position of its last, so redo restores the state after it.
    pub fn from_moves(selection: u32, moves: impl IntoIterator<Item = (u32, [f32; 3], [f32; 3])>) -> StrokeRecord {
        let mut moves: Vec<(u32, [f32; 3], [f32; 3])> = moves.into_iter().collect();
        // Stable, so moves of one vertex stay in the order they were made.
        moves.sort_by_key(|m| m.0);
        let mut record = StrokeRecord { selection, indices: Vec::new(), old: Vec::new(), new: Vec::new() };
        let mut i = 0;
        while i < moves.len() {
            let (index, old, _) = moves[i];
            let mut j = i;
            while j + 1 < moves.len() && moves[j + 1].0 == index {
                j += 1;
            }
            let new = moves[j].2;
            if !same_bits(old, new) {
                record.indices.push(index);
                record.old.push(old);
                record.new.push(new);
            }
            i = j + 1;
        }
        record.shrink();
        record
    }

    /// From what the GPU gathers, `(vertex index, old position)` per move,
    /// and the buffer after the stroke, which gives the new positions.
    /// Repeated indices: the first old position wins.
    pub fn from_old_positions(
        selection: u32,
        old: impl IntoIterator<Item = (u32, [f32; 3])>,
        after: &[[f32; 3]],
    ) -> Result<StrokeRecord, UndoError> {
        let moves = old
            .into_iter()
            .map(|(index, old)| match after.get(index as usize) {
                Some(new) => Ok((index, old, *new)),
                None => Err(UndoError::IndexOutOfRange { selection, index, vertex_count: after.len() }),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(StrokeRecord::from_moves(selection, moves))
    }

    /// The difference between a buffer before and after the stroke.
    pub fn from_buffers(selection: u32, before: &[[f32; 3]], after: &[[f32; 3]]) -> Result<StrokeRecord, UndoError> {
        if before.len() != after.len() {
            return Err(UndoError::LengthMismatch { selection, before: before.len(), after: after.len() });
        }
        if u32::try_from(before.len()).is_err() {
            return Err(UndoError::TooManyVertices { selection, count: before.len() });
        }
        let mut record = StrokeRecord { selection, indices: Vec::new(), old: Vec::new(), new: Vec::new() };
        for (i, (b, a)) in before.iter().zip(after).enumerate() {
            if !same_bits(*b, *a) {
                record.indices.push(i as u32);
                record.old.push(*b);
                record.new.push(*a);
            }
        }
        record.shrink();
        Ok(record)
    }

    fn shrink(&mut self) {
        self.indices.shrink_to_fit();
        self.old.shrink_to_fit();
        self.new.shrink_to_fit();
    }

    /// The selection whose deformable mesh the stroke moved.
    pub fn selection(&self) -> u32 {
        self.selection
    }

    /// How many vertices the stroke moved.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The moved vertices' indices, increasing: with `old_positions` or
    /// `new_positions`, a scatter the GPU can apply as uploaded.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Positions before the stroke, one per entry of `indices`.
    pub fn old_positions(&self) -> &[[f32; 3]] {
        &self.old
    }

    /// Positions after the stroke, one per entry of `indices`.
    pub fn new_positions(&self) -> &[[f32; 3]] {
        &self.new
    }

    /// Memory the record holds: the struct and its three arrays (28 bytes
    /// per moved vertex).
    pub fn bytes(&self) -> usize {
        size_of::<Self>()
            + self.indices.capacity() * size_of::<u32>()
            + (self.old.capacity() + self.new.capacity()) * size_of::<[f32; 3]>()
    }

    /// Checks that every index lies inside a buffer of `vertex_count` vertices.
    pub fn check_fits(&self, vertex_count: usize) -> Result<(), UndoError> {
        match self.indices.last() {
            Some(&index) if index as usize >= vertex_count => {
                Err(UndoError::IndexOutOfRange { selection: self.selection, index, vertex_count })
            }
            _ => Ok(()),
        }
    }

    /// Writes the positions before the stroke back. The buffer is left
    /// untouched if the stroke does not fit it.
    pub fn apply_undo(&self, positions: &mut [[f32; 3]]) -> Result<(), UndoError> {
        self.scatter(positions, &self.old)
    }

    /// Writes the positions after the stroke again. The buffer is left
    /// untouched if the stroke does not fit it.
    pub fn apply_redo(&self, positions: &mut [[f32; 3]]) -> Result<(), UndoError> {
        self.scatter(positions, &self.new)
    }

    fn scatter(&self, positions: &mut [[f32; 3]], values: &[[f32; 3]]) -> Result<(), UndoError> {
        self.check_fits(positions.len())?;
        for (&i, v) in self.indices.iter().zip(values) {
            positions[i as usize] = *v;
        }
        Ok(())
    }
}

/// What a push did to the log.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PushReport {
    /// The pushed stroke's size, [`StrokeRecord::bytes`].
    pub stroke_bytes: usize,
    /// Whether the stroke is in the log: false if it moved nothing, or if it
    /// alone is over the budget (it cannot be undone then).
    pub kept: bool,
    /// Oldest strokes evicted to stay within the budget (the pushed one
    /// included when it is not kept), and their bytes.
    pub evicted: usize,
    pub evicted_bytes: usize,
    /// Strokes that could have been redone, dropped because the new stroke
    /// branches off the history, and their bytes.
    pub redo_dropped: usize,
    pub redo_dropped_bytes: usize,
}

/// Undo and redo stacks of strokes within a memory budget.
#[derive(Clone, Debug)]
pub struct UndoLog {
    budget: usize,
    /// Oldest first; the back is the next to undo.
    undo: VecDeque<StrokeRecord>,
    /// The last is the next to redo.
    redo: Vec<StrokeRecord>,
    bytes: usize,
    evicted_strokes: u64,
    evicted_bytes: u64,
}

impl UndoLog {
    /// An empty log that keeps at most `budget_bytes` of strokes (undo and
    /// redo stacks together).
    pub fn new(budget_bytes: usize) -> UndoLog {
        UndoLog {
            budget: budget_bytes,
            undo: VecDeque::new(),
            redo: Vec::new(),
            bytes: 0,
            evicted_strokes: 0,
            evicted_bytes: 0,
        }
    }

    pub fn budget(&self) -> usize {
        self.budget
    }

    /// Bytes held by all strokes in the log.
    pub fn bytes(&self) -> usize {
        self.bytes
    }

    /// Strokes that can be undone.
    pub fn undo_depth(&self) -> usize {
        self.undo.len()
    }

    /// Strokes that can be redone.
    pub fn redo_depth(&self) -> usize {
        self.redo.len()
    }

    /// Strokes and bytes evicted over the log's life, for reports.
    pub fn evicted_total(&self) -> (u64, u64) {
        (self.evicted_strokes, self.evicted_bytes)
    }

    /// Records a stroke that has been applied. It clears the redo stack and
    /// evicts the oldest strokes while the log is over its budget. A stroke
    /// that moved nothing is not a step: it is ignored and the redo stack is
    /// kept, since the buffer is unchanged.
    pub fn push(&mut self, stroke: StrokeRecord) -> PushReport {
        let mut report = PushReport { stroke_bytes: stroke.bytes(), ..PushReport::default() };
        if stroke.is_empty() {
            return report;
        }
        for dropped in self.redo.drain(..) {
            report.redo_dropped += 1;
            report.redo_dropped_bytes += dropped.bytes();
        }
        self.bytes -= report.redo_dropped_bytes;
        self.bytes += report.stroke_bytes;
        self.undo.push_back(stroke);
        while self.bytes > self.budget {
            let Some(oldest) = self.undo.pop_front() else { break };
            let b = oldest.bytes();
            self.bytes -= b;
            report.evicted += 1;
            report.evicted_bytes += b;
        }
        report.kept = !self.undo.is_empty();
        self.evicted_strokes += report.evicted as u64;
        self.evicted_bytes += report.evicted_bytes as u64;
        report
    }

    /// The stroke [`undo`](Self::undo) would take back, if any.
    pub fn peek_undo(&self) -> Option<&StrokeRecord> {
        self.undo.back()
    }

    /// The stroke [`redo`](Self::redo) would apply again, if any.
    pub fn peek_redo(&self) -> Option<&StrokeRecord> {
        self.redo.last()
    }

    /// Moves the last stroke to the redo stack and returns it; the caller
    /// writes its old positions back (e.g. [`StrokeRecord::apply_undo`] or
    /// a GPU scatter).
    pub fn undo(&mut self) -> Option<&StrokeRecord> {
        let stroke = self.undo.pop_back()?;
        self.redo.push(stroke);
        self.redo.last()
    }

    /// Moves the last undone stroke back to the undo stack and returns it;
    /// the caller writes its new positions again.
    pub fn redo(&mut self) -> Option<&StrokeRecord> {
        let stroke = self.redo.pop()?;
        self.undo.push_back(stroke);
        self.undo.back()
    }

    /// Undoes the last stroke on `positions`, the buffer of its selection
    /// (see [`peek_undo`](Self::peek_undo)). If the stroke does not fit the
    /// buffer, neither the buffer nor the log changes.
    pub fn apply_undo(&mut self, positions: &mut [[f32; 3]]) -> Result<Option<&StrokeRecord>, UndoError> {
        match self.undo.back() {
            None => Ok(None),
            Some(stroke) => {
                stroke.apply_undo(positions)?;
                Ok(self.undo())
            }
        }
    }

    /// Redoes the last undone stroke on `positions`, the buffer of its
    /// selection (see [`peek_redo`](Self::peek_redo)). If the stroke does not
    /// fit the buffer, neither the buffer nor the log changes.
    pub fn apply_redo(&mut self, positions: &mut [[f32; 3]]) -> Result<Option<&StrokeRecord>, UndoError> {
        match self.redo.last() {
            None => Ok(None),
            Some(stroke) => {
                stroke.apply_redo(positions)?;
                Ok(self.redo())
            }
        }
    }

    /// Forgets every stroke, e.g. when a saved state replaces the meshes.
    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
        self.bytes = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_rng::{Rng, TestValues};
    use super::*;

    fn bits(buf: &[[f32; 3]]) -> Vec<[u32; 3]> {
        buf.iter().map(|p| p.map(f32::to_bits)).collect()
    }

    /// Applies a random stroke to `buf` the way the brush does (several
    /// poses, a vertex may move more than once) and returns its record.
    fn random_stroke(rng: &mut Rng, selection: u32, buf: &mut [[f32; 3]], moves: usize) -> StrokeRecord {
        let mut log = Vec::new();
        for _ in 0..moves {
            let i = rng.below(buf.len());
            let new = rng.position();
            log.push((i as u32, buf[i], new));
            buf[i] = new;
        }
        StrokeRecord::from_moves(selection, log)
    }

    #[test]
    fn undo_redo_undo_is_bit_exact() {
        let mut rng = Rng(7);
        let original = rng.buffer(2000);
        let mut buf = original.clone();
        let mut log = UndoLog::new(usize::MAX);
        let mut after = Vec::new();
        for _ in 0..5 {
            let s = random_stroke(&mut rng, 3, &mut buf, 700);
            assert!(!s.is_empty());
            assert!(log.push(s).kept);
            after.push(buf.clone());
        }
        let final_state = buf.clone();
        // Undo everything: the original, bit for bit.
        for k in (0..5).rev() {
            assert_eq!(bits(&buf), bits(&after[k]));
            assert_eq!(log.apply_undo(&mut buf).unwrap().unwrap().selection(), 3);
        }
        assert_eq!(bits(&buf), bits(&original));
        assert!(log.apply_undo(&mut buf).unwrap().is_none());
        // Redo everything, then undo once and redo once.
        for state in &after {
            log.apply_redo(&mut buf).unwrap().unwrap();
            assert_eq!(bits(&buf), bits(state));
        }
        assert!(log.apply_redo(&mut buf).unwrap().is_none());
        assert_eq!(bits(&buf), bits(&final_state));
        log.apply_undo(&mut buf).unwrap();
        assert_eq!(bits(&buf), bits(&after[3]));
        log.apply_redo(&mut buf).unwrap();
        log.apply_undo(&mut buf).unwrap();
        assert_eq!(bits(&buf), bits(&after[3]));
    }

    #[test]
    fn repeated_moves_keep_the_first_old_and_last_new() {
        let s = StrokeRecord::from_moves(
            0,
            [
                (5, [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]),
                (2, [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]),
                (5, [2.0, 2.0, 2.0], [3.0, 3.0, 3.0]),
                (5, [3.0, 3.0, 3.0], [4.0, 4.0, 4.0]),
                // Moved and moved back: no net change, no entry.
                (7, [1.0, 0.0, 0.0], [9.0, 0.0, 0.0]),
                (7, [9.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ],
        );
        assert_eq!(s.indices(), &[2, 5]);
        assert_eq!(s.old_positions(), &[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]);
        assert_eq!(s.new_positions(), &[[0.5, 0.0, 0.0], [4.0, 4.0, 4.0]]);
    }

    #[test]
    fn the_three_constructors_agree() {
        let mut rng = Rng(11);
        let before = rng.buffer(500);
        let mut after = before.clone();
        let mut gathered = Vec::new();
        let mut moves = Vec::new();
        for _ in 0..300 {
            let i = rng.below(after.len());
            let new = rng.position();
            gathered.push((i as u32, after[i]));
            moves.push((i as u32, after[i], new));
            after[i] = new;
        }
        // -0.0 replacing 0.0 is a change the buffer holds, so it is recorded.
        let mut b2 = before.clone();
        b2[0] = [0.0, 1.0, 2.0];
        let mut a2 = after.clone();
        a2[0] = [-0.0, 1.0, 2.0];
        let from_moves = StrokeRecord::from_moves(1, moves);
        let from_old = StrokeRecord::from_old_positions(1, gathered, &after).unwrap();
        let from_diff = StrokeRecord::from_buffers(1, &before, &after).unwrap();
        assert_eq!(bits(from_moves.old_positions()), bits(from_diff.old_positions()));
        assert_eq!(bits(from_old.new_positions()), bits(from_diff.new_positions()));
        assert_eq!(from_moves.indices(), from_diff.indices());
        assert_eq!(from_old.indices(), from_diff.indices());
        let signed = StrokeRecord::from_buffers(1, &b2, &a2).unwrap();
        assert_eq!(signed.indices()[0], 0);
    }

    /// A stroke moving `n` distinct vertices starting at `first`, so its
    /// size is known in advance.
    fn distinct_stroke(rng: &mut Rng, buf: &mut [[f32; 3]], first: usize, n: usize) -> StrokeRecord {
        let moves: Vec<_> = (0..n)
            .map(|k| {
                let i = (first + k) % buf.len();
                let mut new = rng.position();
                while same_bits(new, buf[i]) {
                    new = rng.position();
                }
                let m = (i as u32, buf[i], new);
                buf[i] = new;
                m
            })
            .collect();
        StrokeRecord::from_moves(0, moves)
    }

    #[test]
    fn eviction_follows_the_budget() {
        let mut rng = Rng(3);
        let mut buf = rng.buffer(1000);
        let original = buf.clone();
        let mut after = Vec::new();
        let mut strokes = Vec::new();
        for k in 0..4 {
            strokes.push(distinct_stroke(&mut rng, &mut buf, k * 50, 100));
            after.push(buf.clone());
        }
        let size = strokes[0].bytes();
        assert!(strokes.iter().all(|s| s.bytes() == size && s.len() == 100));
        // Room for two strokes, not three.
        let mut log = UndoLog::new(3 * size - 1);
        let reports: Vec<PushReport> = strokes.iter().cloned().map(|s| log.push(s)).collect();
        assert!(reports.iter().all(|r| r.kept && r.stroke_bytes == size));
        assert_eq!(reports.iter().map(|r| r.evicted).collect::<Vec<_>>(), vec![0, 0, 1, 1]);
        assert_eq!(reports.iter().map(|r| r.evicted_bytes).sum::<usize>(), 2 * size);
        assert_eq!(log.evicted_total(), (2, 2 * size as u64));
        assert_eq!((log.undo_depth(), log.bytes()), (2, 2 * size));
        // Undoing all that is left gives the state after stroke 1, not the original.
        assert_eq!(log.apply_undo(&mut buf).unwrap(), Some(&strokes[3]));
        assert_eq!(log.apply_undo(&mut buf).unwrap(), Some(&strokes[2]));
        assert_eq!(log.apply_undo(&mut buf).unwrap(), None);
        assert_eq!(bits(&buf), bits(&after[1]));
        assert_ne!(bits(&buf), bits(&original));
    }

    #[test]
    fn a_stroke_over_the_budget_is_not_kept() {
        let mut rng = Rng(5);
        let mut buf = rng.buffer(100);
        let small = random_stroke(&mut rng, 0, &mut buf, 5);
        let big = random_stroke(&mut rng, 0, &mut buf, 90);
        let mut log = UndoLog::new(small.bytes());
        assert!(log.push(small.clone()).kept);
        let r = log.push(big.clone());
        assert!(!r.kept);
        assert_eq!(r.evicted, 2);
        assert_eq!(r.evicted_bytes, small.bytes() + big.bytes());
        assert_eq!((log.undo_depth(), log.bytes()), (0, 0));
        // A zero budget keeps nothing.
        let mut none = UndoLog::new(0);
        assert!(!none.push(small).kept);
        assert_eq!(none.undo_depth(), 0);
    }

    #[test]
    fn a_push_clears_redo() {
        let mut rng = Rng(9);
        let mut buf = rng.buffer(200);
        let mut log = UndoLog::new(1 << 20);
        let a = random_stroke(&mut rng, 0, &mut buf, 20);
        let b = random_stroke(&mut rng, 1, &mut buf, 20);
        let c = random_stroke(&mut rng, 0, &mut buf, 20);
        log.push(a.clone());
        log.push(b.clone());
        log.undo();
        assert_eq!(log.redo_depth(), 1);
        assert_eq!(log.peek_redo(), Some(&b));
        let r = log.push(c.clone());
        assert_eq!((r.redo_dropped, r.redo_dropped_bytes), (1, b.bytes()));
        assert_eq!(log.redo_depth(), 0);
        assert!(log.redo().is_none());
        assert_eq!(log.bytes(), a.bytes() + c.bytes());
        // An empty stroke is not a step and keeps what can be redone.
        log.undo();
        let r = log.push(StrokeRecord::from_moves(0, []));
        assert!(!r.kept);
        assert_eq!((log.undo_depth(), log.redo_depth()), (1, 1));
    }

    #[test]
    fn bytes_are_counted_per_stroke_and_in_total() {
        let s = StrokeRecord::from_moves(0, (0..1000u32).map(|i| (i * 2, [i as f32; 3], [i as f32 + 1.0; 3])));
        assert_eq!(s.len(), 1000);
        assert_eq!(s.bytes(), size_of::<StrokeRecord>() + 1000 * 28);
        let t = StrokeRecord::from_moves(1, [(3, [0.0; 3], [1.0; 3])]);
        let mut log = UndoLog::new(usize::MAX);
        log.push(s.clone());
        log.push(t.clone());
        assert_eq!(log.bytes(), s.bytes() + t.bytes());
        // Undo and redo move strokes between stacks; the total stays.
        log.undo();
        log.undo();
        assert_eq!(log.bytes(), s.bytes() + t.bytes());
        log.redo();
        assert_eq!(log.bytes(), s.bytes() + t.bytes());
        log.clear();
        assert_eq!((log.bytes(), log.undo_depth(), log.redo_depth()), (0, 0, 0));
    }

    #[test]
    fn a_stroke_that_does_not_fit_changes_nothing() {
        let s = StrokeRecord::from_moves(4, [(1, [0.0; 3], [1.0; 3]), (10, [0.0; 3], [1.0; 3])]);
        let mut buf = vec![[5.0f32; 3]; 10];
        let err = s.apply_undo(&mut buf).unwrap_err();
        assert_eq!(err, UndoError::IndexOutOfRange { selection: 4, index: 10, vertex_count: 10 });
        assert!(err.to_string().contains("selection 4") && err.to_string().contains("10 vertices"));
        assert_eq!(buf, vec![[5.0f32; 3]; 10]);
        let mut log = UndoLog::new(usize::MAX);
        log.push(s);
        assert!(log.apply_undo(&mut buf).is_err());
        assert_eq!((log.undo_depth(), log.redo_depth()), (1, 0));
        assert_eq!(buf, vec![[5.0f32; 3]; 10]);
        assert!(matches!(
            StrokeRecord::from_buffers(0, &buf, &buf[..3]),
            Err(UndoError::LengthMismatch { before: 10, after: 3, .. })
        ));
        assert!(matches!(
            StrokeRecord::from_old_positions(2, [(10, [0.0; 3])], &buf),
            Err(UndoError::IndexOutOfRange { selection: 2, index: 10, vertex_count: 10 })
        ));
    }
}
