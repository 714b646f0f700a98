//! A column ray-caster (Wolfenstein-style) for the first-person maze: one DDA ray per image
//! column finds the nearest wall, floor and ceiling are cast per row, and sprites (apples, the
//! goal) are billboards drawn against a per-column depth buffer. Looking up or down shears the
//! image vertically (the horizon moves), which is what a ray-caster can do for pitch; crouching
//! lowers the eye.
//!
//! World units are maze cells (1 × 1, walls 1 high, the eye 0.5 high); x runs along columns and
//! y along rows, so cell (row i, column j) covers [j, j+1) × [i, i+1). Yaw 0 looks along +x;
//! positive yaw turns towards +y (to the right on screen).

/// An RGB colour.
pub type Rgb = [u8; 3];

/// What the camera sees from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Position (x, y) in cells.
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Yaw in radians.
    pub yaw: f64,
    /// Pitch in radians (positive looks up).
    pub pitch: f64,
    /// Eye height above the floor, walls being 1 high.
    pub eye: f64,
}

/// A billboard: a disc standing at a floor position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sprite {
    /// Position (x, y) in cells.
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// Height of the disc's centre above the floor.
    pub height: f64,
    /// Radius.
    pub radius: f64,
    /// Colour.
    pub colour: Rgb,
}

/// Image size and field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Horizontal field of view, degrees (Quake's `cg_fov`, 90).
    pub fov_degrees: f64,
}

const SKY: Rgb = [110, 150, 200];
const FLOOR_A: Rgb = [96, 84, 70];
const FLOOR_B: Rgb = [124, 110, 92];
const WALL: Rgb = [176, 150, 120];
const WALL_EDGE: Rgb = [92, 70, 52];

fn shade(c: Rgb, k: f64) -> Rgb {
    let f = |v: u8| (f64::from(v) * k).round().clamp(0.0, 255.0) as u8;
    [f(c[0]), f(c[1]), f(c[2])]
}

/// Distance fog: far things darken, so depth reads from brightness.
fn fog(distance: f64) -> f64 {
    0.35 + 0.65 * (-distance / 6.0).exp()
}

/// Renders `view` of the maze (`wall(col, row)` true where a cell is solid; outside is solid)
/// into `out`, `height × width × 3` bytes, row-major (HWC).
pub fn render(lens: &Lens, view: &View, wall: &dyn Fn(i64, i64) -> bool, sprites: &[Sprite], out: &mut [u8]) {
    let (w, h) = (lens.width, lens.height);
    debug_assert_eq!(out.len(), w * h * 3);
    let half_tan = (lens.fov_degrees.to_radians() / 2.0).tan();
    let focal = (w as f64 / 2.0) / half_tan;
    let horizon = h as f64 / 2.0 + view.pitch.tan() * focal;
    let (dir_x, dir_y) = (view.yaw.cos(), view.yaw.sin());
    // The camera plane: to the right of the view direction, scaled by tan(fov/2).
    let (plane_x, plane_y) = (-dir_y * half_tan, dir_x * half_tan);
    let mut depth = vec![f64::INFINITY; w];
    let put = |out: &mut [u8], row: usize, col: usize, c: Rgb| {
        let i = (row * w + col) * 3;
        out[i..i + 3].copy_from_slice(&c);
    };
    for (col, column_depth) in depth.iter_mut().enumerate() {
        let cam = 2.0 * (col as f64 + 0.5) / w as f64 - 1.0;
        let (rx, ry) = (dir_x + plane_x * cam, dir_y + plane_y * cam);
        let (dist, side, along) = cast(view.x, view.y, rx, ry, wall);
        *column_depth = dist;
        let top = horizon - (1.0 - view.eye) * focal / dist;
        let bottom = horizon + view.eye * focal / dist;
        // A dark band at each cell edge lets the agent see motion along a wall.
        let edge = along.fract();
        let base = if !(0.06..=0.94).contains(&edge) { WALL_EDGE } else { WALL };
        let wall_colour = shade(base, fog(dist) * if side { 0.75 } else { 1.0 });
        for row in 0..h {
            let y = row as f64 + 0.5;
            if y >= top && y < bottom {
                put(out, row, col, wall_colour);
            } else if y >= bottom {
                // Floor: the row's distance along the view direction, then the world point.
                let d = view.eye * focal / (y - horizon).max(1e-9);
                let (fx, fy) = (view.x + rx * d, view.y + ry * d);
                let checker = ((fx * 2.0).floor() as i64 + (fy * 2.0).floor() as i64).rem_euclid(2) == 0;
                put(out, row, col, shade(if checker { FLOOR_A } else { FLOOR_B }, fog(d)));
            } else {
                let d = (1.0 - view.eye) * focal / (horizon - y).max(1e-9);
                put(out, row, col, shade(SKY, 0.8 + 0.2 * fog(d)));
            }
        }
    }
    // Sprites, far to near, each pixel only where it is nearer than the wall of its column.
    let mut order: Vec<(f64, &Sprite)> = sprites
        .iter()
        .filter_map(|s| {
            let (dx, dy) = (s.x - view.x, s.y - view.y);
            let forward = dx * dir_x + dy * dir_y;
            (forward > 0.05).then_some((forward, s))
        })
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (forward, s) in order {
        let (dx, dy) = (s.x - view.x, s.y - view.y);
        let lateral = dx * -dir_y + dy * dir_x;
        let cx = w as f64 / 2.0 + focal * lateral / forward;
        let cy = horizon + (view.eye - s.height) * focal / forward;
        let r = focal * s.radius / forward;
        let colour = shade(s.colour, fog(forward));
        let (c0, c1) = ((cx - r).floor().max(0.0) as usize, ((cx + r).ceil().max(0.0) as usize).min(w));
        let (r0, r1) = ((cy - r).floor().max(0.0) as usize, ((cy + r).ceil().max(0.0) as usize).min(h));
        for (col, &wall_depth) in depth.iter().enumerate().take(c1).skip(c0) {
            if forward >= wall_depth {
                continue;
            }
            for row in r0..r1 {
                let (px, py) = (col as f64 + 0.5 - cx, row as f64 + 0.5 - cy);
                if px * px + py * py <= r * r {
                    put(out, row, col, colour);
                }
            }
        }
    }
}

/// DDA from (x, y) along (rx, ry): the perpendicular distance to the first solid cell, whether
/// the hit face is a y-face (for shading), and the hit point's coordinate along the face.
fn cast(x: f64, y: f64, rx: f64, ry: f64, wall: &dyn Fn(i64, i64) -> bool) -> (f64, bool, f64) {
    let (mut cx, mut cy) = (x.floor() as i64, y.floor() as i64);
    let delta_x = if rx == 0.0 { f64::INFINITY } else { (1.0 / rx).abs() };
    let delta_y = if ry == 0.0 { f64::INFINITY } else { (1.0 / ry).abs() };
    let (step_x, mut side_x) =
        if rx < 0.0 { (-1, (x - cx as f64) * delta_x) } else { (1, (cx as f64 + 1.0 - x) * delta_x) };
    let (step_y, mut side_y) =
        if ry < 0.0 { (-1, (y - cy as f64) * delta_y) } else { (1, (cy as f64 + 1.0 - y) * delta_y) };
    for _ in 0..256 {
        let y_face = if side_x < side_y {
            side_x += delta_x;
            cx += step_x;
            false
        } else {
            side_y += delta_y;
            cy += step_y;
            true
        };
        if wall(cx, cy) {
            let dist = if y_face { side_y - delta_y } else { side_x - delta_x };
            let dist = dist.max(1e-6);
            let along = if y_face { x + dist * rx } else { y + dist * ry };
            return (dist, y_face, along);
        }
    }
    (f64::INFINITY, false, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(out: &[u8], w: usize, row: usize, col: usize) -> Rgb {
        let i = (row * w + col) * 3;
        [out[i], out[i + 1], out[i + 2]]
    }

    /// A corridor along +x: solid everywhere except row 0, columns 0..len.
    fn corridor(len: i64) -> impl Fn(i64, i64) -> bool {
        move |c, r| !(r == 0 && (0..len).contains(&c))
    }

    #[test]
    fn a_near_wall_fills_more_rows_than_a_far_one() {
        let lens = Lens { width: 16, height: 32, fov_degrees: 90.0 };
        let mut near = vec![0; 16 * 32 * 3];
        let mut far = near.clone();
        let view = |x| View { x, y: 0.5, yaw: 0.0, pitch: 0.0, eye: 0.5 };
        render(&lens, &view(8.0), &corridor(10), &[], &mut near);
        render(&lens, &view(1.0), &corridor(10), &[], &mut far);
        // A column's wall pixels share one colour, and the horizon row is always wall.
        let wall_rows = |img: &[u8]| (0..32).filter(|&r| pixel(img, 16, r, 8) == pixel(img, 16, 16, 8)).count();
        // The end wall 1.5 cells away covers far more of the centre column than from 8.5 away.
        assert!(wall_rows(&near) > 2 * wall_rows(&far), "{} vs {}", wall_rows(&near), wall_rows(&far));
    }

    #[test]
    fn a_sprite_ahead_is_drawn_and_hidden_behind_a_wall() {
        let lens = Lens { width: 16, height: 16, fov_degrees: 90.0 };
        let red = [255, 0, 0];
        let sprite = |x| Sprite { x, y: 0.5, height: 0.5, radius: 0.3, colour: red };
        let view = View { x: 0.5, y: 0.5, yaw: 0.0, pitch: 0.0, eye: 0.5 };
        let mut out = vec![0; 16 * 16 * 3];
        render(&lens, &view, &corridor(10), &[sprite(3.5)], &mut out);
        let centre = pixel(&out, 16, 8, 8);
        assert!(centre[0] > 100 && centre[1] == 0, "{centre:?}");
        // Beyond the corridor's end wall (x = 10) it is not seen.
        render(&lens, &view, &corridor(10), &[sprite(12.5)], &mut out);
        assert_ne!(pixel(&out, 16, 8, 8)[1], 0);
    }

    #[test]
    fn looking_up_moves_the_horizon_down() {
        let lens = Lens { width: 8, height: 32, fov_degrees: 90.0 };
        let mut level = vec![0; 8 * 32 * 3];
        let mut up = level.clone();
        let view = |pitch| View { x: 0.5, y: 0.5, yaw: 0.0, pitch, eye: 0.5 };
        let open = |_: i64, _: i64| false;
        render(&lens, &view(0.0), &open, &[], &mut level);
        render(&lens, &view(0.3), &open, &[], &mut up);
        let sky_rows = |img: &[u8]| (0..32).filter(|&r| pixel(img, 8, r, 4)[2] > pixel(img, 8, r, 4)[0] + 40).count();
        assert!(sky_rows(&up) > sky_rows(&level), "{} vs {}", sky_rows(&up), sky_rows(&level));
    }
}
