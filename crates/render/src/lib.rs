//! PNG renders of the fleet's state, for people.
//!
//! One image: a title line over a 4×2 grid of panels — navigation map (or, when the scene
//! has one, the estimator's importance estimate), ground truth, fleet, ASV idleness, total
//! idleness, miopic map, visited mask — and an eighth slot holding the shared 0..1 colour
//! bar and the legend. Row 0 of the grid is at the top (north up).
use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context, Result};
use hetpatrol_grid::{Cell, GridMap};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

/// Everything a render shows. Fields are row-major over `map`.
pub struct Scene<'a> {
    /// The lake.
    pub map: &'a GridMap,
    /// Title line (seed, step, noise…).
    pub title: String,
    /// Ground truth.
    pub truth: &'a [f32],
    /// Per ASV, its cells so far, oldest first (the last is where it is).
    pub asv_trails: &'a [Vec<Cell>],
    /// Per drone, its photo cells so far, oldest first.
    pub drone_trails: &'a [Vec<Cell>],
    /// ASV idleness.
    pub asv_idleness: &'a [f32],
    /// Total idleness.
    pub total_idleness: &'a [f32],
    /// Miopic map; `None` when the renderer did not observe it (a multi-process launch
    /// sees only what is published), drawn as a grey panel so it is not mistaken for data.
    pub miopic: Option<&'a [f32]>,
    /// Visited mask.
    pub visited: &'a [bool],
    /// Drone camera side, to outline the last snapshot.
    pub camera_side: usize,
    /// The published importance estimate, shown in place of the navigation map: the panel a
    /// person compares with the ground truth beside it.
    pub estimate: Option<&'a [f32]>,
}

/// Writes `scene` as a PNG.
///
/// Scalar panels map `0..1` through a viridis-like colour map (values outside are clamped),
/// draw land grey whatever its value, and draw non-finite water values magenta. The cell size
/// is chosen so a 57×60 lake gives an image of about 1300×700 pixels; no side exceeds about
/// 4000 pixels. Fails, naming the field, when a field's length is not `rows * cols` or a trail
/// leaves the grid; fails when the file cannot be written.
pub fn render_png(scene: &Scene<'_>, path: &Path) -> Result<()> {
    let (width, height, rgb) = render_rgb(scene)?;
    let mut backend = BitMapBackend::new(path, (width, height));
    backend
        .blit_bitmap((0, 0), (width, height), &rgb)
        .map_err(|e| anyhow!("rendering {}: {e}", path.display()))?;
    backend
        .present()
        .map_err(|e| anyhow!("writing {}: {e}", path.display()))?;
    Ok(())
}

type Rgb = (u8, u8, u8);

const LAND: Rgb = (150, 150, 150);
const NAV_WATER: Rgb = (58, 124, 186);
const FLEET_WATER: Rgb = (214, 232, 245);
const NON_FINITE: Rgb = (255, 0, 255);
const FRAME: Rgb = (60, 60, 60);
const DRONE: Rgb = (0, 60, 220);
/// Tab10 without its blue, which the drones own.
const ASV_COLOURS: [Rgb; 9] = [
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (20, 20, 20),
];
/// Viridis sampled at 0, 0.1, …, 1; interpolated linearly in between.
const VIRIDIS: [Rgb; 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5f, 0x8d),
    (0x2a, 0x78, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x22, 0xa8, 0x84),
    (0x44, 0xbf, 0x70),
    (0x7a, 0xd1, 0x51),
    (0xbd, 0xdf, 0x26),
    (0xfd, 0xe7, 0x25),
];

const PANEL_TITLES: [&str; 8] = [
    "navigation map",
    "ground truth",
    "fleet",
    "ASV idleness",
    "total idleness",
    "miopic map",
    "visited mask",
    "scale and legend",
];

/// Registers the embedded font once per process; `false` means draw no text at all, since
/// plotters has no built-in font and a CI machine may have none either.
fn fonts_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, ttf_noto_sans::REGULAR).is_ok()
    })
}

/// Pixel geometry of the figure.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Layout {
    rows: usize,
    cols: usize,
    /// Pixels per cell; below 1 only when the cap forces several cells into one pixel.
    scale: f64,
    map_w: u32,
    map_h: u32,
    slot_w: u32,
    slot_h: u32,
    width: u32,
    height: u32,
}

const PANEL_COLS: u32 = 4;
const PANEL_ROWS: u32 = 2;
const MARGIN: u32 = 20;
const GAP_X: u32 = 24;
const GAP_Y: u32 = 14;
const TITLE_H: u32 = 44;
const PANEL_TITLE_H: u32 = 26;
/// Keeps panel titles and the legend legible on tiny grids.
const MIN_SLOT_W: u32 = 150;
const MIN_SLOT_H: u32 = 140;
const TARGET_W: f64 = 1400.0;
const TARGET_H: f64 = 900.0;
const MAX_SIDE_PX: f64 = 4000.0;
const MIN_CELL_PX: f64 = 2.0;
const MAX_CELL_PX: f64 = 32.0;

impl Layout {
    fn new(rows: usize, cols: usize) -> Layout {
        let fixed_w = f64::from(2 * MARGIN + (PANEL_COLS - 1) * GAP_X);
        let fixed_h =
            f64::from(TITLE_H + PANEL_ROWS * PANEL_TITLE_H + (PANEL_ROWS - 1) * GAP_Y + MARGIN);
        let (r, c) = (rows.max(1) as f64, cols.max(1) as f64);
        let fit = |w: f64, h: f64| {
            ((w - fixed_w) / (f64::from(PANEL_COLS) * c))
                .min((h - fixed_h) / (f64::from(PANEL_ROWS) * r))
        };
        let mut scale = fit(TARGET_W, TARGET_H)
            .floor()
            .clamp(MIN_CELL_PX, MAX_CELL_PX);
        let cap = fit(MAX_SIDE_PX, MAX_SIDE_PX);
        if scale > cap {
            // Whole pixels keep cells uniform; fractions only once a cell must be under 1 px.
            scale = if cap >= 1.0 { cap.floor() } else { cap };
        }
        let map_w = ((c * scale).floor() as u32).max(1);
        let map_h = ((r * scale).floor() as u32).max(1);
        let slot_w = map_w.max(MIN_SLOT_W);
        let slot_h = map_h.max(MIN_SLOT_H);
        Layout {
            rows,
            cols,
            scale,
            map_w,
            map_h,
            slot_w,
            slot_h,
            width: fixed_w as u32 + PANEL_COLS * slot_w,
            height: fixed_h as u32 + PANEL_ROWS * slot_h,
        }
    }

    /// Top-left pixel of slot `k`'s drawing area (below its title).
    fn slot_origin(&self, k: usize) -> (i32, i32) {
        let (i, j) = (k as u32 % PANEL_COLS, k as u32 / PANEL_COLS);
        let x = MARGIN + i * (self.slot_w + GAP_X);
        let y = TITLE_H + j * (PANEL_TITLE_H + self.slot_h + GAP_Y) + PANEL_TITLE_H;
        (x as i32, y as i32)
    }

    /// Top-left pixel of panel `k`'s map, centred in its slot.
    fn map_origin(&self, k: usize) -> (i32, i32) {
        let (x, y) = self.slot_origin(k);
        (
            x + ((self.slot_w - self.map_w) / 2) as i32,
            y + ((self.slot_h - self.map_h) / 2) as i32,
        )
    }

    /// Pixel span `[start, end)` of row or column `i` inside a map; empty when the cap packs
    /// several cells into one pixel, so the spans still tile the map exactly.
    fn span(&self, i: usize) -> (i32, i32) {
        let start = (i as f64 * self.scale).floor() as i32;
        let end = ((i + 1) as f64 * self.scale).floor() as i32;
        (start, end)
    }

    /// Pixel at the centre of `cell` in panel `k`.
    fn centre(&self, k: usize, cell: Cell) -> (i32, i32) {
        let (ox, oy) = self.map_origin(k);
        let x = ((f64::from(cell.col) + 0.5) * self.scale).floor() as i32;
        let y = ((f64::from(cell.row) + 0.5) * self.scale).floor() as i32;
        (ox + x, oy + y)
    }
}

/// An RGB image being painted by hand before plotters draws lines and text over it.
struct Canvas {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Canvas {
    /// Fills `[x0, x1) × [y0, y1)`, clipped to the image.
    fn fill(&mut self, (x0, y0): (i32, i32), (x1, y1): (i32, i32), colour: Rgb) {
        let (w, h) = (self.width as i32, self.height as i32);
        let (x0, x1) = (x0.clamp(0, w), x1.clamp(0, w));
        let (y0, y1) = (y0.clamp(0, h), y1.clamp(0, h));
        for y in y0..y1 {
            let row = (y as usize * self.width as usize + x0 as usize) * 3;
            let end = row + (x1 - x0) as usize * 3;
            for px in self.rgb[row..end].chunks_exact_mut(3) {
                px.copy_from_slice(&[colour.0, colour.1, colour.2]);
            }
        }
    }
}

fn viridis(v: f32) -> Rgb {
    let t = f64::from(v.clamp(0.0, 1.0)) * (VIRIDIS.len() - 1) as f64;
    let i = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + (f64::from(q) - f64::from(p)) * f).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn scalar_colour(v: f32, water: bool) -> Rgb {
    if !water {
        LAND
    } else if !v.is_finite() {
        NON_FINITE
    } else {
        viridis(v)
    }
}

fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn check_len(name: &str, len: usize, map: &GridMap) -> Result<()> {
    let need = map.rows() * map.cols();
    if len != need {
        bail!(
            "render: {name} has {len} values but the {}×{} map needs {need}",
            map.rows(),
            map.cols()
        );
    }
    Ok(())
}

fn check_trails(name: &str, trails: &[Vec<Cell>], map: &GridMap) -> Result<()> {
    for (k, trail) in trails.iter().enumerate() {
        if let Some((i, c)) = trail.iter().enumerate().find(|(_, c)| !map.contains(**c)) {
            bail!(
                "render: {name}[{k}][{i}] = {c} lies outside the {}×{} map",
                map.rows(),
                map.cols()
            );
        }
    }
    Ok(())
}

fn check(scene: &Scene<'_>) -> Result<()> {
    let map = scene.map;
    check_len("truth", scene.truth.len(), map)?;
    check_len("asv_idleness", scene.asv_idleness.len(), map)?;
    check_len("total_idleness", scene.total_idleness.len(), map)?;
    if let Some(m) = scene.miopic {
        check_len("miopic", m.len(), map)?;
    }
    check_len("visited", scene.visited.len(), map)?;
    if let Some(e) = scene.estimate {
        check_len("estimate", e.len(), map)?;
    }
    check_trails("asv_trails", scene.asv_trails, map)?;
    check_trails("drone_trails", scene.drone_trails, map)?;
    Ok(())
}

/// Renders `scene` into a row-major RGB buffer: `(width, height, pixels)`.
fn render_rgb(scene: &Scene<'_>) -> Result<(u32, u32, Vec<u8>)> {
    check(scene)?;
    let map = scene.map;
    let layout = Layout::new(map.rows(), map.cols());
    let mut canvas = Canvas {
        width: layout.width,
        height: layout.height,
        rgb: vec![255; layout.width as usize * layout.height as usize * 3],
    };
    paint_cells(&mut canvas, &layout, scene);
    let legend = Legend::new(
        &layout,
        scene.asv_trails.len(),
        !scene.drone_trails.is_empty(),
    );
    legend.paint(&mut canvas);

    let text = fonts_ready();
    {
        let root = BitMapBackend::with_buffer(&mut canvas.rgb, (layout.width, layout.height))
            .into_drawing_area();
        draw_overlays(&root, &layout, scene, &legend, text)
            .map_err(|e| anyhow!("render: drawing failed: {e}"))?;
        root.present()
            .map_err(|e| anyhow!("render: drawing failed: {e}"))?;
    }
    Ok((canvas.width, canvas.height, canvas.rgb))
}

/// Paints every cell of the seven map panels as a filled rectangle. Done on the raw buffer
/// rather than through plotters so cell edges are exact and large grids stay fast.
fn paint_cells(canvas: &mut Canvas, layout: &Layout, scene: &Scene<'_>) {
    let water = scene.map.water_mask();
    let panels: [&dyn Fn(usize) -> Rgb; 7] = [
        &|i| match scene.estimate {
            Some(e) => scalar_colour(e[i], water[i]),
            None if water[i] => NAV_WATER,
            None => LAND,
        },
        &|i| scalar_colour(scene.truth[i], water[i]),
        &|i| if water[i] { FLEET_WATER } else { LAND },
        &|i| scalar_colour(scene.asv_idleness[i], water[i]),
        &|i| scalar_colour(scene.total_idleness[i], water[i]),
        &|i| match scene.miopic {
            Some(m) => scalar_colour(m[i], water[i]),
            None => LAND,
        },
        &|i| scalar_colour(f32::from(u8::from(scene.visited[i])), water[i]),
    ];
    let cols: Vec<(i32, i32)> = (0..layout.cols).map(|c| layout.span(c)).collect();
    for (k, colour_of) in panels.iter().enumerate() {
        let (ox, oy) = layout.map_origin(k);
        for r in 0..layout.rows {
            let (y0, y1) = layout.span(r);
            if y0 == y1 {
                continue;
            }
            for (c, &(x0, x1)) in cols.iter().enumerate() {
                if x0 == x1 {
                    continue;
                }
                let colour = colour_of(r * layout.cols + c);
                canvas.fill((ox + x0, oy + y0), (ox + x1, oy + y1), colour);
            }
        }
    }
}

/// Where the colour bar and legend entries of slot 7 go.
struct Legend {
    bar: ((i32, i32), (i32, i32)),
    entries: Vec<LegendEntry>,
}

struct LegendEntry {
    at: (i32, i32),
    kind: Swatch,
    label: String,
}

enum Swatch {
    Fill(Rgb),
    /// Text only.
    Blank,
    Line(Rgb),
    Dashed(Rgb),
}

const LEGEND_ROW: i32 = 18;
const SWATCH: i32 = 12;

impl Legend {
    fn new(layout: &Layout, asvs: usize, drones: bool) -> Legend {
        let (sx, sy) = layout.slot_origin(7);
        let bar_h = (layout.slot_h as i32 - 16).clamp(20, 400);
        let bar = ((sx + 6, sy + 8), (sx + 24, sy + 8 + bar_h));
        let mut entries = vec![
            (Swatch::Fill(NAV_WATER), "water".to_string()),
            (Swatch::Fill(LAND), "land".to_string()),
            (Swatch::Fill(NON_FINITE), "non-finite".to_string()),
        ];
        entries.extend((0..asvs).map(|k| {
            (
                Swatch::Line(ASV_COLOURS[k % ASV_COLOURS.len()]),
                format!("ASV {k}"),
            )
        }));
        if drones {
            entries.push((Swatch::Dashed(DRONE), "drones".to_string()));
        }
        let x = sx + 62;
        let bottom = sy + layout.slot_h as i32;
        let fits = ((bottom - sy - 8) / LEGEND_ROW).max(0) as usize;
        let mut entries: Vec<LegendEntry> = entries
            .into_iter()
            .enumerate()
            .map(|(i, (kind, label))| LegendEntry {
                at: (x, sy + 8 + i as i32 * LEGEND_ROW),
                kind,
                label,
            })
            .collect();
        if entries.len() > fits {
            // The last row that fits says how many were left out instead of overflowing.
            let dropped = entries.len() + 1 - fits;
            entries.truncate(fits.saturating_sub(1));
            if fits > 0 {
                entries.push(LegendEntry {
                    at: (x, sy + 8 + (fits as i32 - 1) * LEGEND_ROW),
                    kind: Swatch::Blank,
                    label: format!("+{dropped} more"),
                });
            }
        }
        Legend { bar, entries }
    }

    fn paint(&self, canvas: &mut Canvas) {
        let ((x0, y0), (x1, y1)) = self.bar;
        let h = (y1 - y0).max(2);
        for y in y0..y1 {
            let t = 1.0 - (y - y0) as f32 / (h - 1) as f32;
            canvas.fill((x0, y), (x1, y + 1), viridis(t));
        }
        for e in &self.entries {
            if let Swatch::Fill(c) = e.kind {
                canvas.fill(e.at, (e.at.0 + SWATCH, e.at.1 + SWATCH), c);
            }
        }
    }
}

/// Sizes must be even: plotters' ab_glyph path truncates `size / 2 + top` per glyph, and an odd
/// size makes glyphs jump a pixel up or down.
fn text_style(size: u32, pos: Pos) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font())
        .color(&BLACK)
        .pos(pos)
}

/// Draws everything that is not a cell: frames, trails, camera squares and, when a font is
/// available, the text.
fn draw_overlays<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    scene: &Scene<'_>,
    legend: &Legend,
    text: bool,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let frame = ShapeStyle::from(&rgb(FRAME)).stroke_width(1);
    for k in 0..7 {
        let (x, y) = layout.map_origin(k);
        let (w, h) = (layout.map_w as i32, layout.map_h as i32);
        root.draw(&Rectangle::new([(x - 1, y - 1), (x + w, y + h)], frame))?;
    }
    draw_fleet(root, layout, scene)?;

    let ((bx0, by0), (bx1, by1)) = legend.bar;
    root.draw(&Rectangle::new([(bx0 - 1, by0 - 1), (bx1, by1)], frame))?;
    for e in &legend.entries {
        let (x, y) = e.at;
        let mid = y + SWATCH / 2;
        match e.kind {
            Swatch::Fill(_) => {
                root.draw(&Rectangle::new(
                    [(x - 1, y - 1), (x + SWATCH, y + SWATCH)],
                    frame,
                ))?;
            }
            Swatch::Blank => {}
            Swatch::Line(c) => {
                let style = ShapeStyle::from(&rgb(c)).stroke_width(3);
                root.draw(&PathElement::new(vec![(x, mid), (x + SWATCH, mid)], style))?;
            }
            Swatch::Dashed(c) => {
                let style = ShapeStyle::from(&rgb(c)).stroke_width(1);
                root.draw(&DashedPathElement::new(
                    vec![(x - 2, mid), (x + SWATCH + 2, mid)],
                    4,
                    2,
                    style,
                ))?;
            }
        }
    }

    if !text {
        return Ok(());
    }
    let centre_top = Pos::new(HPos::Center, VPos::Top);
    let left_mid = Pos::new(HPos::Left, VPos::Center);
    root.draw_text(
        &scene.title,
        &text_style(20, centre_top),
        (layout.width as i32 / 2, 12),
    )?;
    for (k, &title) in PANEL_TITLES.iter().enumerate() {
        let title = match k {
            0 if scene.estimate.is_some() => "importance estimate",
            5 if scene.miopic.is_none() => "miopic map (not observed)",
            _ => title,
        };
        let (x, y) = layout.slot_origin(k);
        let at = (x + layout.slot_w as i32 / 2, y - PANEL_TITLE_H as i32 + 5);
        root.draw_text(title, &text_style(16, centre_top), at)?;
    }
    let small = text_style(14, left_mid);
    root.draw_text("1", &small, (bx1 + 4, by0 + 4))?;
    root.draw_text("0", &small, (bx1 + 4, by1 - 5))?;
    for e in &legend.entries {
        root.draw_text(&e.label, &small, (e.at.0 + SWATCH + 6, e.at.1 + SWATCH / 2))?;
    }
    Ok(())
}

fn draw_fleet<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    scene: &Scene<'_>,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const FLEET: usize = 2;
    let s = layout.scale;
    let trail_w = (s * 0.4).round().clamp(1.0, 4.0) as u32;
    let dot_r = (s * 0.8).round().clamp(3.0, 10.0) as i32;
    let photo_r = (s * 0.25).round().clamp(1.0, 4.0) as i32;
    let drone_w = if s >= 8.0 { 2 } else { 1 };

    for trail in scene.drone_trails {
        let style = ShapeStyle::from(&rgb(DRONE)).stroke_width(drone_w);
        let points: Vec<(i32, i32)> = trail.iter().map(|&c| layout.centre(FLEET, c)).collect();
        if points.len() > 1 {
            root.draw(&DashedPathElement::new(points.clone(), 6, 4, style))?;
        }
        for &p in &points {
            root.draw(&Circle::new(p, photo_r, rgb(DRONE).filled()))?;
        }
        if let (Some(&last), true) = (trail.last(), scene.camera_side > 0) {
            draw_camera_square(root, layout, last, scene.camera_side, drone_w + 1)?;
        }
    }
    for (k, trail) in scene.asv_trails.iter().enumerate() {
        let colour = rgb(ASV_COLOURS[k % ASV_COLOURS.len()]);
        let points: Vec<(i32, i32)> = trail.iter().map(|&c| layout.centre(FLEET, c)).collect();
        if points.len() > 1 {
            root.draw(&PathElement::new(
                points.clone(),
                ShapeStyle::from(&colour).stroke_width(trail_w),
            ))?;
        }
        if let Some(&here) = points.last() {
            root.draw(&Circle::new(here, dot_r, colour.filled()))?;
            root.draw(&Circle::new(
                here,
                dot_r,
                ShapeStyle::from(&BLACK).stroke_width(1),
            ))?;
        }
    }
    Ok(())
}

/// Outlines the `side`×`side` block centred on `at` (clipped to the grid), as a camera sees it.
fn draw_camera_square<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
    at: Cell,
    side: usize,
    stroke: u32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    const FLEET: usize = 2;
    let half = (side / 2) as i64;
    let side = side as i64;
    let clip = |centre: i32, n: usize| {
        let lo = (i64::from(centre) - half).clamp(0, n as i64 - 1) as usize;
        let hi = (i64::from(centre) - half + side - 1).clamp(0, n as i64 - 1) as usize;
        (lo, hi)
    };
    let (r0, r1) = clip(at.row, layout.rows);
    let (c0, c1) = clip(at.col, layout.cols);
    let (ox, oy) = layout.map_origin(FLEET);
    let upper_left = (ox + layout.span(c0).0, oy + layout.span(r0).0);
    let bottom_right = (ox + layout.span(c1).1 - 1, oy + layout.span(r1).1 - 1);
    let style = ShapeStyle::from(&rgb(DRONE)).stroke_width(stroke);
    root.draw(&Rectangle::new([upper_left, bottom_right], style))?;
    Ok(())
}

/// A short axis label: three significant digits, no trailing zeros.
fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let decimals = (2 - v.abs().log10().floor() as i64).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// Colours of the series of a plot, in order (Tab10; they repeat beyond ten).
const SERIES_COLOURS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Draws line series `(name, points)` to a PNG; `log_y` for a log axis.
pub fn plot_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    log_y: bool,
) -> Result<()> {
    use plotters::prelude::*;
    let text = fonts_ready();
    let pts = series
        .iter()
        .flat_map(|s| s.1.iter())
        .filter(|p| p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        if !log_y || y > 0.0 {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 1e-3, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y1 = y0 * 2.0 + 1e-6;
    }
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut b = ChartBuilder::on(&root);
    b.margin(12);
    if text {
        b.caption(title, ("sans-serif", 20))
            .x_label_area_size(36)
            .y_label_area_size(64);
    }
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart.map_err(|e| anyhow::anyhow!("{e}"))?;
            if text {
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .x_label_formatter(&|v| tick_label(*v))
                    .y_label_formatter(&|v| tick_label(*v))
                    .draw()
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
            for (k, (name, s)) in series.iter().enumerate() {
                let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
                let data: Vec<(f64, f64)> = s
                    .iter()
                    .copied()
                    .filter(|p| p.1.is_finite() && (!log_y || p.1 > 0.0))
                    .collect();
                let drawn = chart
                    .draw_series(std::iter::once(PathElement::new(data, c.stroke_width(2))))
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                if text {
                    drawn.label(name.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                    });
                }
            }
            if text {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
        }};
    }
    if log_y {
        draw!(b.build_cartesian_2d(x0..x1, (y0.max(1e-9)..y1).log_scale()));
    } else {
        draw!(b.build_cartesian_2d(x0..x1, y0.min(0.0)..y1));
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Draws grouped bars to a PNG: one group per name in `groups`, one bar per series in each
/// (a missing value leaves its slot empty), so figures of one kind stand side by side.
pub fn plot_bars(
    path: &Path,
    title: &str,
    y_label: &str,
    groups: &[String],
    series: &[(String, Vec<Option<f64>>)],
) -> Result<()> {
    use plotters::prelude::*;
    if series
        .iter()
        .any(|(name, v)| v.len() != groups.len() || name.is_empty())
    {
        bail!("plot_bars: every series needs a name and one value per group");
    }
    let text = fonts_ready();
    let top = series
        .iter()
        .flat_map(|s| s.1.iter().flatten())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let top = if top > 0.0 { top * 1.12 } else { 1.0 };
    let root = BitMapBackend::new(path, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let mut b = ChartBuilder::on(&root);
    b.margin(12);
    if text {
        b.caption(title, ("sans-serif", 20))
            .x_label_area_size(36)
            .y_label_area_size(64);
    }
    let n = groups.len().max(1);
    let mut chart = b
        .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0.0..top)
        .map_err(|e| anyhow!("{e}"))?;
    if text {
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|v| {
                let k = v.round();
                if (v - k).abs() < 1e-6 && k >= 0.0 {
                    groups.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .y_label_formatter(&|v| tick_label(*v))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    // Bars fill 80% of each group's slot.
    let width = 0.8 / series.len().max(1) as f64;
    for (k, (name, values)) in series.iter().enumerate() {
        let c = SERIES_COLOURS[k % SERIES_COLOURS.len()];
        let left = |g: usize| g as f64 - 0.4 + k as f64 * width;
        let bars = values.iter().enumerate().filter_map(|(g, v)| {
            v.filter(|v| v.is_finite())
                .map(|v| Rectangle::new([(left(g), 0.0), (left(g) + width * 0.92, v)], c.filled()))
        });
        let drawn = chart.draw_series(bars).map_err(|e| anyhow!("{e}"))?;
        if text {
            drawn
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
    }
    if text {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.010000000000001), "0.01");
        assert_eq!(tick_label(0.002), "0.002");
        assert_eq!(tick_label(0.00045), "0.00045");
        assert_eq!(tick_label(1000.0), "1000");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(0.0), "0");
    }

    const ROWS: usize = 12;
    const COLS: usize = 15;

    /// An elliptical lake with an island, so land shows inside and around the water.
    fn lake() -> GridMap {
        let mut water = vec![false; ROWS * COLS];
        for r in 0..ROWS {
            for c in 0..COLS {
                let (dr, dc) = ((r as f64 - 5.5) / 5.0, (c as f64 - 7.0) / 6.5);
                let island = (5..=6).contains(&r) && (6..=7).contains(&c);
                water[r * COLS + c] = dr * dr + dc * dc <= 1.0 && !island;
            }
        }
        GridMap::new(ROWS, COLS, water, None).expect("valid lake")
    }

    struct Fields {
        truth: Vec<f32>,
        asv: Vec<f32>,
        total: Vec<f32>,
        miopic: Vec<f32>,
        visited: Vec<bool>,
        asv_trails: Vec<Vec<Cell>>,
        drone_trails: Vec<Vec<Cell>>,
    }

    fn fields() -> Fields {
        let n = ROWS * COLS;
        let at = |i: usize| ((i / COLS) as f32, (i % COLS) as f32);
        Fields {
            truth: (0..n).map(|i| at(i).1 / (COLS - 1) as f32).collect(),
            asv: (0..n).map(|i| at(i).0 / (ROWS - 1) as f32).collect(),
            total: (0..n)
                .map(|i| {
                    if (i / COLS + i % COLS) % 2 == 1 {
                        0.9
                    } else {
                        0.2
                    }
                })
                .collect(),
            miopic: (0..n).map(|i| if i % 7 == 0 { 0.7 } else { 0.0 }).collect(),
            visited: (0..n).map(|i| i % COLS < 6).collect(),
            asv_trails: vec![
                vec![
                    Cell::new(2, 3),
                    Cell::new(3, 4),
                    Cell::new(4, 5),
                    Cell::new(4, 4),
                ],
                vec![Cell::new(9, 10), Cell::new(8, 10), Cell::new(7, 11)],
            ],
            drone_trails: vec![vec![Cell::new(3, 10), Cell::new(8, 3), Cell::new(6, 11)]],
        }
    }

    fn scene<'a>(map: &'a GridMap, f: &'a Fields) -> Scene<'a> {
        Scene {
            map,
            title: "seed 7 · step 42 · FishEyeNoise".to_string(),
            truth: &f.truth,
            asv_trails: &f.asv_trails,
            drone_trails: &f.drone_trails,
            asv_idleness: &f.asv,
            total_idleness: &f.total,
            miopic: Some(&f.miopic),
            visited: &f.visited,
            camera_side: 5,
            estimate: None,
        }
    }

    fn pixel(rgb: &[u8], width: u32, (x, y): (i32, i32)) -> Rgb {
        let i = (y as usize * width as usize + x as usize) * 3;
        (rgb[i], rgb[i + 1], rgb[i + 2])
    }

    fn panel_pixels(rgb: &[u8], layout: &Layout, k: usize) -> Vec<u8> {
        let (ox, oy) = layout.map_origin(k);
        let mut out = Vec::new();
        for y in oy..oy + layout.map_h as i32 {
            let start = (y as usize * layout.width as usize + ox as usize) * 3;
            out.extend_from_slice(&rgb[start..start + layout.map_w as usize * 3]);
        }
        out
    }

    fn png_size(bytes: &[u8]) -> (u32, u32) {
        assert!(bytes.len() > 33, "PNG too short");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR", "first chunk is IHDR");
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        (be(&bytes[16..20]), be(&bytes[20..24]))
    }

    #[test]
    fn writes_a_png_of_the_layout_size() {
        let (map, f) = (lake(), fields());
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("scene.png");
        render_png(&scene(&map, &f), &path).expect("render");
        let bytes = std::fs::read(&path).expect("png written");
        let layout = Layout::new(ROWS, COLS);
        assert_eq!(png_size(&bytes), (layout.width, layout.height));
        assert!(
            bytes.ends_with(&[0xae, 0x42, 0x60, 0x82]),
            "IEND chunk closes the file"
        );
    }

    #[test]
    fn an_estimate_takes_the_first_panel_and_an_unobserved_miopic_map_is_grey() {
        let (map, f) = (lake(), fields());
        let estimate: Vec<f32> = (0..ROWS * COLS).map(|i| (i % COLS) as f32 / 20.0).collect();
        let s = Scene {
            estimate: Some(&estimate),
            miopic: None,
            ..scene(&map, &f)
        };
        let (w, _, rgb) = render_rgb(&s).expect("render");
        let layout = Layout::new(ROWS, COLS);
        let c = Cell::new(5, 13);
        assert_eq!(
            pixel(&rgb, w, layout.centre(0, c)),
            viridis(estimate[5 * COLS + 13])
        );
        assert_eq!(pixel(&rgb, w, layout.centre(0, Cell::new(0, 0))), LAND);
        assert_eq!(pixel(&rgb, w, layout.centre(5, c)), LAND);
        let short = vec![0.0; 3];
        let err = render_rgb(&Scene {
            estimate: Some(&short),
            ..scene(&map, &f)
        })
        .expect_err("short estimate");
        assert!(err.to_string().contains("estimate"), "{err}");
    }

    #[test]
    fn panels_differ_and_north_is_up() {
        let (map, f) = (lake(), fields());
        let (w, h, rgb) = render_rgb(&scene(&map, &f)).expect("render");
        let layout = Layout::new(ROWS, COLS);
        assert_eq!((w, h), (layout.width, layout.height));
        assert_eq!(rgb.len(), (w * h * 3) as usize);
        let panels: Vec<Vec<u8>> = (0..7).map(|k| panel_pixels(&rgb, &layout, k)).collect();
        for a in 0..7 {
            for b in a + 1..7 {
                assert_ne!(panels[a], panels[b], "panels {a} and {b} look the same");
            }
        }
        // Cell (0, 0) is land and top-left; the cell below the island's top row is water.
        assert_eq!(pixel(&rgb, w, layout.centre(0, Cell::new(0, 0))), LAND);
        assert_eq!(pixel(&rgb, w, layout.centre(0, Cell::new(5, 2))), NAV_WATER);
        assert_eq!(pixel(&rgb, w, layout.centre(0, Cell::new(5, 6))), LAND);
        // Ground truth grows west to east.
        let west = pixel(&rgb, w, layout.centre(1, Cell::new(5, 1)));
        let east = pixel(&rgb, w, layout.centre(1, Cell::new(5, 13)));
        assert_eq!(west, viridis(f.truth[5 * COLS + 1]));
        assert_eq!(east, viridis(f.truth[5 * COLS + 13]));
        // ASV idleness grows north to south.
        let north = pixel(&rgb, w, layout.centre(3, Cell::new(1, 7)));
        assert_eq!(north, viridis(f.asv[COLS + 7]));
        // The current ASV cell carries its dot.
        let here = pixel(&rgb, w, layout.centre(2, Cell::new(4, 4)));
        assert_eq!(here, ASV_COLOURS[0]);
        // Something other than white was drawn above the panels (the title), when text is on.
        if fonts_ready() {
            let title_band = &rgb[..(w * TITLE_H * 3) as usize];
            assert!(title_band.iter().any(|&b| b < 128), "title text drawn");
        }
    }

    #[test]
    fn non_finite_values_are_magenta() {
        let (map, mut f) = (lake(), fields());
        f.truth[5 * COLS + 3] = f32::NAN;
        f.miopic[6 * COLS + 3] = f32::INFINITY;
        let (w, _, rgb) = render_rgb(&scene(&map, &f)).expect("render");
        let layout = Layout::new(ROWS, COLS);
        assert_eq!(
            pixel(&rgb, w, layout.centre(1, Cell::new(5, 3))),
            NON_FINITE
        );
        assert_eq!(
            pixel(&rgb, w, layout.centre(5, Cell::new(6, 3))),
            NON_FINITE
        );
    }

    #[test]
    fn length_mismatch_names_the_field() {
        let map = lake();
        let mut f = fields();
        f.miopic.pop();
        let err = render_rgb(&scene(&map, &f)).expect_err("short miopic");
        assert!(err.to_string().contains("miopic"), "{err}");
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("bad.png");
        let err = render_png(&scene(&map, &f), &path).expect_err("short miopic");
        assert!(err.to_string().contains("miopic"), "{err}");
        assert!(!path.exists(), "no file for a rejected scene");

        let mut f = fields();
        f.visited.push(true);
        let err = render_rgb(&scene(&map, &f)).expect_err("long visited");
        assert!(err.to_string().contains("visited"), "{err}");
    }

    #[test]
    fn unwritable_path_is_an_error() {
        let (map, f) = (lake(), fields());
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("missing").join("scene.png");
        assert!(render_png(&scene(&map, &f), &path).is_err());
    }

    #[test]
    fn off_grid_trail_is_an_error() {
        let map = lake();
        let mut f = fields();
        f.drone_trails[0].push(Cell::new(-1, 3));
        let err = render_rgb(&scene(&map, &f)).expect_err("off-grid photo");
        assert!(err.to_string().contains("drone_trails[0][3]"), "{err}");
    }

    #[test]
    fn layout_scales_with_the_grid() {
        let lake = Layout::new(57, 60);
        assert!((1200..=1500).contains(&lake.width), "{lake:?}");
        assert!((600..=950).contains(&lake.height), "{lake:?}");
        assert_eq!(lake.scale, 5.0);
        let tiny = Layout::new(1, 1);
        assert!(tiny.scale <= MAX_CELL_PX && tiny.width >= 4 * MIN_SLOT_W);
        let mid = Layout::new(300, 400);
        assert_eq!(mid.scale, 2.0);
        for (r, c) in [(700, 300), (4096, 4096), (1, 4096), (4096, 1)] {
            let l = Layout::new(r, c);
            assert!(l.width <= 4000 && l.height <= 4000, "{l:?}");
            assert!(l.map_w >= 1 && l.map_h >= 1);
        }
    }

    #[test]
    fn bars_write_a_png_and_refuse_ragged_series() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("bars.png");
        let groups = vec!["NoNoise".to_owned(), "NoDrone".to_owned()];
        let series = vec![
            ("ours".to_owned(), vec![Some(0.02), Some(0.035)]),
            ("thesis".to_owned(), vec![Some(0.0078), None]),
        ];
        plot_bars(&path, "W_RMSE", "W_RMSE", &groups, &series).expect("bars");
        let bytes = std::fs::read(&path).expect("png written");
        assert_eq!(png_size(&bytes), (900, 520));
        let ragged = vec![("ours".to_owned(), vec![Some(0.02)])];
        let err = plot_bars(&path, "W_RMSE", "W_RMSE", &groups, &ragged).expect_err("ragged");
        assert!(err.to_string().contains("one value per group"), "{err}");
    }

    #[test]
    fn renders_when_cells_are_smaller_than_a_pixel() {
        let (rows, cols) = (40, 1200);
        let water: Vec<bool> = (0..rows * cols).map(|i| (i % cols) % 3 != 0).collect();
        let map = GridMap::new(rows, cols, water, None).expect("valid map");
        let n = rows * cols;
        let values: Vec<f32> = (0..n).map(|i| (i % cols) as f32 / cols as f32).collect();
        let visited = vec![false; n];
        let asv_trails = vec![vec![Cell::new(0, 0), Cell::new(39, 1199)]];
        let drone_trails = vec![vec![Cell::new(20, 600)]];
        let s = Scene {
            map: &map,
            title: String::new(),
            truth: &values,
            asv_trails: &asv_trails,
            drone_trails: &drone_trails,
            asv_idleness: &values,
            total_idleness: &values,
            miopic: Some(&values),
            visited: &visited,
            camera_side: 9,
            estimate: None,
        };
        let (w, h, _) = render_rgb(&s).expect("render");
        assert!(w <= 4000 && h <= 4000, "{w}×{h}");
        assert!(Layout::new(rows, cols).scale < 1.0);
    }
}
