//! The demo's contact sheet: six frames spread over the simulated sequence, rendered
//! (`crowdsort::synth::Renderer`), with one tracker's boxes and ids drawn on them, each cropped
//! to a window at the centre of the scene and laid out 3 x 2 in one PNG.

use std::path::Path;

use anyhow::{Context, Result};
use crowdsort::detect::annotate::TrackPainter;
use crowdsort::io::MotRecord;
use crowdsort::synth::SynthSequence;
use crowdsort::synth::render::Renderer;
use crowdsort::trackers::TrackOutput;
use image::{Rgb, RgbImage, imageops};

/// Tiles per row and rows.
const GRID: (u32, u32) = (3, 2);
/// Size of one tile in the sheet.
const TILE: (u32, u32) = (640, 360);
/// Size of the window cut from each frame (twice the tile: people stay recognisable).
const WINDOW: (u32, u32) = (1280, 720);
/// Height of the caption strip above each tile.
const CAPTION: u32 = 22;

/// Writes the contact sheet of `tracks` (one tracker's result rows) on `seq` to `path`. Each
/// tile is captioned with its frame number and the number of tracks in it.
pub fn write(seq: &SynthSequence, tracks: &[MotRecord], path: &Path) -> Result<()> {
    let n = seq.frames.len() as u32;
    let tiles = GRID.0 * GRID.1;
    let picks: Vec<u32> = (0..tiles).map(|k| 1 + (n - 1) * (k + 1) / tiles).collect();
    let mut renderer = Renderer::new(seq.width, seq.height, 90)?;
    let mut painter = TrackPainter::new(1);
    let (ww, wh) = (WINDOW.0.min(seq.width), WINDOW.1.min(seq.height));
    let (x0, y0) = ((seq.width - ww) / 2, (seq.height - wh) / 2);
    let mut sheet = RgbImage::from_pixel(
        GRID.0 * TILE.0,
        GRID.1 * (TILE.1 + CAPTION),
        Rgb([250, 250, 250]),
    );
    let mut slot = 0;
    for f in &seq.frames {
        if !picks.contains(&f.frame) {
            renderer.advance(f);
            continue;
        }
        let mut img = renderer.render(f);
        let outs: Vec<TrackOutput> = tracks
            .iter()
            .filter(|r| r.frame == f.frame)
            .map(|r| TrackOutput {
                id: r.id as u64,
                tlwh: r.tlwh().map(|v| v as f32),
                score: r.conf as f32,
            })
            .collect();
        // Drawn on the window alone so that outlines and ids keep their size in the tile.
        let mut window = imageops::crop(&mut img, x0, y0, ww, wh).to_image();
        let shifted: Vec<TrackOutput> = outs
            .iter()
            .map(|t| TrackOutput {
                tlwh: [
                    t.tlwh[0] - x0 as f32,
                    t.tlwh[1] - y0 as f32,
                    t.tlwh[2],
                    t.tlwh[3],
                ],
                ..*t
            })
            .collect();
        painter.draw(&mut window, f.frame, &shifted);
        let tile = imageops::resize(&window, TILE.0, TILE.1, imageops::FilterType::Triangle);
        let (tx, ty) = (
            (slot % GRID.0) * TILE.0,
            (slot / GRID.0) * (TILE.1 + CAPTION),
        );
        imageops::replace(&mut sheet, &tile, i64::from(tx), i64::from(ty + CAPTION));
        caption(&mut sheet, tx + 6, ty + 4, f.frame, outs.len() as u64);
        slot += 1;
    }
    let mut png = Vec::new();
    image::DynamicImage::ImageRgb8(sheet)
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .context("encoding the contact sheet")?;
    crowdsort::io::write_atomic(path, &png)?;
    Ok(())
}

/// `FRAME N: M TRACKS` in the built-in bitmap font.
fn caption(sheet: &mut RgbImage, x: u32, y: u32, frame: u32, tracks: u64) {
    let text = format!("frame {frame}: {tracks} tracks");
    crowdsort::detect::paint::draw_text(sheet, &text, i64::from(x), i64::from(y), 2, [40, 40, 40]);
}
