//! The text overlay, drawn onto the RGB frame after MuJoCo has rendered it.
//!
//! Why not MuJoCo's own `mjr_overlay`: the renderer reads the pixels back
//! inside the same call that draws the scene, so there is no point between
//! the two at which to draw text; and the figures already ship a TrueType
//! font (scripts/setup-fonts.sh), which ab_glyph rasterizes.

use ab_glyph::{Font, FontVec, PxScale, ScaleFont, point};
use std::collections::HashMap;

/// One character's coverage bitmap at the HUD's size.
struct Glyph {
    /// Offset of the bitmap's top-left corner from the pen position on the
    /// baseline (px).
    left: i32,
    top: i32,
    width: usize,
    height: usize,
    coverage: Vec<u8>,
    advance: f32,
}

/// Draws lines of text with a translucent dark box behind them.
pub struct Hud {
    font: FontVec,
    scale: PxScale,
    /// Rasterized once per character: a frame draws the same few dozen.
    glyphs: HashMap<char, Glyph>,
}

impl Hud {
    /// `font` is a TrueType/OpenType file's bytes; `px` the text height.
    pub fn new(font: Vec<u8>, px: f32) -> Result<Self, String> {
        let font = FontVec::try_from_vec(font)
            .map_err(|_| "the overlay font is not a TrueType/OpenType font".to_string())?;
        Ok(Self {
            font,
            scale: PxScale::from(px),
            glyphs: HashMap::new(),
        })
    }

    fn line_height(&self) -> f32 {
        let s = self.font.as_scaled(self.scale);
        s.height() + s.line_gap()
    }

    fn glyph(&mut self, c: char) -> &Glyph {
        let (font, scale) = (&self.font, self.scale);
        self.glyphs.entry(c).or_insert_with(|| {
            let scaled = font.as_scaled(scale);
            let id = font.glyph_id(c);
            let advance = scaled.h_advance(id);
            let glyph = id.with_scale_and_position(scale, point(0.0, 0.0));
            match font.outline_glyph(glyph) {
                Some(og) => {
                    let b = og.px_bounds();
                    let (width, height) = (b.width() as usize, b.height() as usize);
                    let mut coverage = vec![0u8; width * height];
                    og.draw(|x, y, c| {
                        let (x, y) = (x as usize, y as usize);
                        if x < width && y < height {
                            coverage[y * width + x] = (c.clamp(0.0, 1.0) * 255.0) as u8;
                        }
                    });
                    Glyph {
                        left: b.min.x as i32,
                        top: b.min.y as i32,
                        width,
                        height,
                        coverage,
                        advance,
                    }
                }
                None => Glyph {
                    left: 0,
                    top: 0,
                    width: 0,
                    height: 0,
                    coverage: Vec::new(),
                    advance,
                },
            }
        })
    }

    /// The width (px) of `text` on one line.
    pub fn text_width(&mut self, text: &str) -> f32 {
        text.chars().map(|c| self.glyph(c).advance).sum()
    }

    /// Draws `lines` with their top-left corner at `(x, y)` into the
    /// `width` x `height` RGB image `rgb`, white on a box darkened to 45%.
    pub fn draw(
        &mut self,
        rgb: &mut [u8],
        width: usize,
        height: usize,
        x: i32,
        y: i32,
        lines: &[&str],
    ) {
        if lines.is_empty() {
            return;
        }
        let lh = self.line_height();
        let pad = (lh * 0.3) as i32;
        let box_w = lines
            .iter()
            .map(|l| self.text_width(l))
            .fold(0.0f32, f32::max) as i32
            + 2 * pad;
        let box_h = (lh * lines.len() as f32) as i32 + 2 * pad;
        for py in y.max(0)..(y + box_h).min(height as i32) {
            for px in x.max(0)..(x + box_w).min(width as i32) {
                let o = (py as usize * width + px as usize) * 3;
                for v in &mut rgb[o..o + 3] {
                    *v = (u16::from(*v) * 45 / 100) as u8;
                }
            }
        }
        let ascent = self.font.as_scaled(self.scale).ascent();
        for (k, line) in lines.iter().enumerate() {
            let mut pen_x = (x + pad) as f32;
            let baseline = y as f32 + pad as f32 + ascent + k as f32 * lh;
            for c in line.chars() {
                let g = self.glyph(c);
                let gx = pen_x.round() as i32 + g.left;
                let gy = baseline.round() as i32 + g.top;
                for row in 0..g.height {
                    let py = gy + row as i32;
                    if py < 0 || py >= height as i32 {
                        continue;
                    }
                    for col in 0..g.width {
                        let px = gx + col as i32;
                        if px < 0 || px >= width as i32 {
                            continue;
                        }
                        let a = u16::from(g.coverage[row * g.width + col]);
                        if a == 0 {
                            continue;
                        }
                        let o = (py as usize * width + px as usize) * 3;
                        for v in &mut rgb[o..o + 3] {
                            *v = ((u16::from(*v) * (255 - a) + 255 * a) / 255) as u8;
                        }
                    }
                }
                pen_x += g.advance;
            }
        }
    }
}
