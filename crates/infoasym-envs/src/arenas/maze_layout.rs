//! A seeded maze generator after labmaze's `RandomMaze` (DeepMind Lab's): an odd grid of text
//! cells, up to `max_rooms` odd-sized rooms placed without overlap, the rest filled with
//! corridors by recursive backtracking (two-cell steps), every pair of adjacent regions joined by
//! one opening, then dead ends removed (`simplify`). `'*'` is a wall, `' '` open floor.
//!
//! Differences from labmaze, which is C++ behind Python: no doors, no extra connections, no
//! horseshoe removal, and the layout is regenerated from the episode's own RNG (labmaze draws
//! from numpy's global one). The test below checks what a task relies on: odd sizes, a wall
//! border, every open cell reachable from every other, rooms where asked.

use rand::Rng;
use rand::seq::SliceRandom;
use std::collections::{BTreeMap, VecDeque};

/// Parameters of the generator (labmaze's defaults: 11 × 11, 4 rooms of 3–5 cells).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MazeParams {
    /// Columns (odd, ≥ 5).
    pub width: usize,
    /// Rows (odd, ≥ 5).
    pub height: usize,
    /// Rooms to try to place.
    pub max_rooms: usize,
    /// Smallest room side (odd cells).
    pub room_min_size: usize,
    /// Largest room side.
    pub room_max_size: usize,
}

/// How many fresh draws [`MazeLayout::try_generate`] makes before it reports the layout.
pub const MAX_ATTEMPTS: usize = 1000;

/// Steps 1–3 of the generator, before dead ends are filled (the tests check these steps on it;
/// the generator itself reads only `open` and `room`).
#[derive(Debug, Clone)]
#[cfg_attr(not(test), allow(dead_code))]
struct Carved {
    open: Vec<Vec<bool>>,
    room: Vec<Vec<Option<usize>>>,
    /// Region of each cell carved in steps 1–2 (`usize::MAX` for walls).
    region: Vec<Vec<usize>>,
    /// The opening made between each pair of adjacent regions.
    openings: Vec<((usize, usize), (usize, usize))>,
    /// Every wall cell that could have joined each pair.
    candidates: BTreeMap<(usize, usize), Vec<(usize, usize)>>,
}

/// A generated maze: `cells[row][col]`, true where open.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MazeLayout {
    /// Open cells, `[row][col]`.
    pub open: Vec<Vec<bool>>,
    /// Room index of each cell, when it belongs to a room.
    pub room: Vec<Vec<Option<usize>>>,
}

impl MazeLayout {
    /// Generates a connected maze, retrying with fresh draws where the regions do not all join,
    /// at most [`MAX_ATTEMPTS`] times; past that an error names the layout instead of a hang.
    pub fn try_generate(params: &MazeParams, rng: &mut impl Rng) -> Result<Self, String> {
        Self::generate_until(params, rng, MAX_ATTEMPTS, MazeLayout::connected)
    }

    /// The first of at most `attempts` draws that `accept` takes, or the error naming the layout.
    fn generate_until(
        params: &MazeParams,
        rng: &mut impl Rng,
        attempts: usize,
        accept: impl Fn(&MazeLayout) -> bool,
    ) -> Result<Self, String> {
        for _ in 0..attempts {
            let mut carved = Self::carve(params, rng);
            Self::simplify(&mut carved.open, &carved.room);
            let maze = MazeLayout { open: carved.open, room: carved.room };
            if accept(&maze) {
                return Ok(maze);
            }
        }
        Err(format!(
            "no connected maze in {attempts} attempts for a {} x {} layout with up to {} rooms of {}..={} cells",
            params.width, params.height, params.max_rooms, params.room_min_size, params.room_max_size
        ))
    }

    /// [`Self::try_generate`] for layouts a task file's checks accepted (odd sizes, rooms that fit
    /// inside the walls), where every region borders another and gets an opening to it, so the
    /// first attempt joins; a failure there is a bug in this generator, reported with the layout.
    pub fn generate(params: &MazeParams, rng: &mut impl Rng) -> Self {
        Self::try_generate(params, rng).unwrap_or_else(|why| panic!("maze generator: {why}"))
    }

    /// Steps 1–3: rooms, corridors, one opening per pair of adjacent regions.
    fn carve(p: &MazeParams, rng: &mut impl Rng) -> Carved {
        let (w, h) = (p.width | 1, p.height | 1);
        let mut open = vec![vec![false; w]; h];
        let mut room = vec![vec![None; w]; h];
        let mut region = vec![vec![usize::MAX; w]; h];
        let mut regions = 0;
        // 1. Rooms: odd sides, odd top-left corners, kept one wall apart.
        let odd = |lo: usize, hi: usize, rng: &mut dyn rand::RngCore| {
            let options: Vec<usize> = (lo..=hi).filter(|v| v % 2 == 1).collect();
            options[rng.random_range(0..options.len())]
        };
        let max_side = |limit: usize| p.room_max_size.min(limit.saturating_sub(2)).max(1);
        let mut placed = 0;
        for _ in 0..1000 {
            if placed >= p.max_rooms {
                break;
            }
            let rw = odd(p.room_min_size.min(max_side(w)), max_side(w), rng);
            let rh = odd(p.room_min_size.min(max_side(h)), max_side(h), rng);
            if rw + 2 > w || rh + 2 > h {
                break;
            }
            let c0 = odd(1, w - 1 - rw, rng);
            let r0 = odd(1, h - 1 - rh, rng);
            let clear = (r0 - 1..=r0 + rh).all(|r| (c0 - 1..=c0 + rw).all(|c| region[r][c] == usize::MAX));
            if !clear {
                continue;
            }
            for r in r0..r0 + rh {
                for c in c0..c0 + rw {
                    open[r][c] = true;
                    room[r][c] = Some(placed);
                    region[r][c] = regions;
                }
            }
            placed += 1;
            regions += 1;
        }
        // 2. Corridors: a recursive backtracker from every odd cell not yet carved.
        for r0 in (1..h).step_by(2) {
            for c0 in (1..w).step_by(2) {
                if region[r0][c0] != usize::MAX {
                    continue;
                }
                let id = regions;
                regions += 1;
                open[r0][c0] = true;
                region[r0][c0] = id;
                let mut stack = vec![(r0, c0)];
                while let Some(&(r, c)) = stack.last() {
                    let mut steps: Vec<(usize, usize, usize, usize)> = Vec::new();
                    for (dr, dc) in [(-2i64, 0i64), (2, 0), (0, -2), (0, 2)] {
                        let (nr, nc) = (r as i64 + dr, c as i64 + dc);
                        if nr < 1 || nc < 1 || nr >= h as i64 - 1 || nc >= w as i64 - 1 {
                            continue;
                        }
                        let (nr, nc) = (nr as usize, nc as usize);
                        if region[nr][nc] == usize::MAX {
                            steps.push((nr, nc, (r + nr) / 2, (c + nc) / 2));
                        }
                    }
                    if steps.is_empty() {
                        stack.pop();
                        continue;
                    }
                    let (nr, nc, mr, mc) = steps[rng.random_range(0..steps.len())];
                    for (rr, cc) in [(mr, mc), (nr, nc)] {
                        open[rr][cc] = true;
                        region[rr][cc] = id;
                    }
                    stack.push((nr, nc));
                }
            }
        }
        // 3. One opening between every pair of adjacent regions (a wall cell with open cells of
        // two different regions on opposite sides), chosen at random among the candidates.
        let mut joints: BTreeMap<(usize, usize), Vec<(usize, usize)>> = BTreeMap::new();
        for r in 1..h - 1 {
            for c in 1..w - 1 {
                if open[r][c] {
                    continue;
                }
                for ((ar, ac), (br, bc)) in [((r - 1, c), (r + 1, c)), ((r, c - 1), (r, c + 1))] {
                    let (a, b) = (region[ar][ac], region[br][bc]);
                    if open[ar][ac] && open[br][bc] && a != b {
                        joints.entry((a.min(b), a.max(b))).or_default().push((r, c));
                    }
                }
            }
        }
        let mut openings = Vec::with_capacity(joints.len());
        for (&pair, cells) in joints.iter_mut() {
            cells.shuffle(rng);
            let (r, c) = cells[0];
            open[r][c] = true;
            openings.push((pair, (r, c)));
        }
        Carved { open, room, region, openings, candidates: joints }
    }

    /// Step 4: fill corridor dead ends (never room cells) until none is left.
    fn simplify(open: &mut [Vec<bool>], room: &[Vec<Option<usize>>]) {
        let (h, w) = (open.len(), open[0].len());
        loop {
            let mut changed = false;
            for r in 1..h - 1 {
                for c in 1..w - 1 {
                    if !open[r][c] || room[r][c].is_some() {
                        continue;
                    }
                    let exits =
                        [(r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)].iter().filter(|&&(a, b)| open[a][b]).count();
                    if exits <= 1 && Self::open_count(open) > 1 {
                        open[r][c] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
    }

    fn open_count(open: &[Vec<bool>]) -> usize {
        open.iter().flatten().filter(|&&o| o).count()
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.open.len()
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.open.first().map_or(0, Vec::len)
    }

    /// Every open cell `(row, col)`, row-major.
    pub fn open_cells(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (r, row) in self.open.iter().enumerate() {
            for (c, &o) in row.iter().enumerate() {
                if o {
                    out.push((r, c));
                }
            }
        }
        out
    }

    /// Rooms actually placed.
    pub fn rooms(&self) -> usize {
        self.room.iter().flatten().flatten().max().map_or(0, |m| m + 1)
    }

    /// True when every open cell is reachable from every other (4-neighbour moves).
    pub fn connected(&self) -> bool {
        let cells = self.open_cells();
        let Some(&start) = cells.first() else { return false };
        let mut seen = vec![vec![false; self.width()]; self.height()];
        let mut queue = VecDeque::from([start]);
        seen[start.0][start.1] = true;
        let mut count = 0;
        while let Some((r, c)) = queue.pop_front() {
            count += 1;
            for (a, b) in [(r.wrapping_sub(1), c), (r + 1, c), (r, c.wrapping_sub(1)), (r, c + 1)] {
                if self.open.get(a).and_then(|row| row.get(b)).copied().unwrap_or(false) && !seen[a][b] {
                    seen[a][b] = true;
                    queue.push_back((a, b));
                }
            }
        }
        count == cells.len()
    }

    /// The maze as text: `*` walls, `.` open (rooms as their index letter), one line per row.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for (r, row) in self.open.iter().enumerate() {
            for (c, &o) in row.iter().enumerate() {
                out.push(match (o, self.room[r][c]) {
                    (false, _) => '*',
                    (true, Some(k)) => (b'A' + (k % 26) as u8) as char,
                    (true, None) => '.',
                });
            }
            out.push('\n');
        }
        out
    }

    /// Horizontal runs of wall cells `(row, first col, last col)`: one box each.
    pub fn wall_runs(&self) -> Vec<(usize, usize, usize)> {
        let mut runs = Vec::new();
        for (r, row) in self.open.iter().enumerate() {
            let mut c = 0;
            while c < row.len() {
                if row[c] {
                    c += 1;
                    continue;
                }
                let start = c;
                while c < row.len() && !row[c] {
                    c += 1;
                }
                runs.push((r, start, c - 1));
            }
        }
        runs
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn mazes_are_bordered_connected_have_rooms_and_follow_the_seed() {
        let params = MazeParams { width: 11, height: 11, max_rooms: 4, room_min_size: 3, room_max_size: 5 };
        let mut sizes = Vec::new();
        for seed in 0..40 {
            let maze = MazeLayout::generate(&params, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
            assert_eq!((maze.width(), maze.height()), (11, 11));
            assert!(maze.connected(), "seed {seed}:\n{}", maze.to_text());
            for i in 0..11 {
                assert!(!maze.open[0][i] && !maze.open[10][i] && !maze.open[i][0] && !maze.open[i][10], "border");
            }
            assert!(maze.rooms() >= 1, "seed {seed}: no room");
            sizes.push(maze.open_cells().len());
            let again = MazeLayout::generate(&params, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
            assert_eq!(again, maze, "the same seed gives the same maze");
        }
        sizes.sort_unstable();
        assert!(sizes[0] >= 9 && sizes[0] < sizes[39], "layouts vary: {sizes:?}");
    }

    const LAB: MazeParams = MazeParams { width: 11, height: 11, max_rooms: 4, room_min_size: 3, room_max_size: 5 };

    #[test]
    fn no_corridor_dead_end_is_left() {
        for (seed, params) in
            (0..40).map(|s| (s, LAB)).chain((0..10).map(|s| (s, MazeParams { width: 21, height: 15, ..LAB })))
        {
            let maze = MazeLayout::generate(&params, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
            let (h, w) = (maze.height(), maze.width());
            for r in 1..h - 1 {
                for c in 1..w - 1 {
                    if !maze.open[r][c] || maze.room[r][c].is_some() {
                        continue;
                    }
                    let exits = [(r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)]
                        .iter()
                        .filter(|&&(a, b)| maze.open[a][b])
                        .count();
                    assert!(exits >= 2, "seed {seed}: corridor cell ({r}, {c}) is a dead end:\n{}", maze.to_text());
                }
            }
        }
    }

    #[test]
    fn every_pair_of_adjacent_regions_gets_exactly_one_opening() {
        for seed in 0..40 {
            let carved = MazeLayout::carve(&LAB, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
            let (h, w) = (carved.open.len(), carved.open[0].len());
            // Every wall cell between two different regions, found again from the region grid.
            let mut between: BTreeMap<(usize, usize), Vec<(usize, usize)>> = BTreeMap::new();
            for r in 1..h - 1 {
                for c in 1..w - 1 {
                    if carved.region[r][c] != usize::MAX {
                        continue;
                    }
                    for ((ar, ac), (br, bc)) in [((r - 1, c), (r + 1, c)), ((r, c - 1), (r, c + 1))] {
                        let (a, b) = (carved.region[ar][ac], carved.region[br][bc]);
                        if a != usize::MAX && b != usize::MAX && a != b {
                            between.entry((a.min(b), a.max(b))).or_default().push((r, c));
                        }
                    }
                }
            }
            assert_eq!(between.keys().collect::<Vec<_>>(), carved.candidates.keys().collect::<Vec<_>>(), "seed {seed}");
            assert!(between.len() >= 2, "seed {seed}: the layout has {} adjacent pairs", between.len());
            for (pair, cells) in &between {
                let opened = cells.iter().filter(|&&(r, c)| carved.open[r][c]).count();
                assert_eq!(opened, 1, "seed {seed}: regions {pair:?} are joined by {opened} openings");
                assert!(carved.openings.iter().any(|(p, at)| p == pair && cells.contains(at)), "seed {seed}: {pair:?}");
            }
        }
    }

    #[test]
    fn the_retries_are_bounded_and_the_error_names_the_layout() {
        // Layouts the task checks accept always join on the first draw (every region borders
        // another); the bound is exercised with a predicate no maze meets.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let err = MazeLayout::generate_until(&LAB, &mut rng, 7, |_| false).unwrap_err();
        assert!(err.contains("7 attempts") && err.contains("11 x 11") && err.contains("4 rooms of 3..=5"), "{err}");
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert!(MazeLayout::generate_until(&LAB, &mut rng, 1, MazeLayout::connected).is_ok(), "joins at once");
    }
}
