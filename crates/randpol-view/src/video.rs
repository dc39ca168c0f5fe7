//! Frames to files: MP4 (H.264), GIF, or a PNG still.
//!
//! MP4 goes through the `ffmpeg` program (libx264, yuv420p, the index at
//! the front so a browser starts playing at once): the one maintained H.264
//! encoder every machine can get from its package manager, fed raw RGB on
//! its stdin, as imageio and moviepy do. GIF and PNG use the `gif` and `png`
//! crates. Every writer fills `.NAME.partial` beside the target and renames
//! it into place only once the file is complete.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

use crate::ViewError;

/// The Debian package that provides `ffmpeg`.
pub const FFMPEG_PACKAGE: &str = "ffmpeg";

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VideoFormat {
    Mp4,
    Gif,
    /// One still: the first frame pushed.
    Png,
}

impl VideoFormat {
    /// From the file name's extension.
    pub fn from_path(path: &Path) -> Result<Self, ViewError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("mp4") => Ok(Self::Mp4),
            Some("gif") => Ok(Self::Gif),
            Some("png") => Ok(Self::Png),
            _ => Err(ViewError(format!(
                "{}: unknown video format (the name must end in .mp4, .gif or .png)",
                path.display()
            ))),
        }
    }
}

/// What a finished file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoSummary {
    pub path: PathBuf,
    pub format: VideoFormat,
    pub frames: usize,
    pub width: usize,
    pub height: usize,
    pub fps: f64,
    pub bytes: u64,
}

enum Sink {
    Ffmpeg {
        child: Child,
        stdin: Option<ChildStdin>,
    },
    Gif(Box<GifSink>),
    Png(Option<Vec<u8>>),
}

/// A GIF with one palette for the whole clip: 232 colours learned
/// (NeuQuant) from the first frame, and 24 fixed ramps of the arrows'
/// green and orange and of grey, which the first frame may not show (a
/// robot at rest has no measured-velocity arrow). The scene's colours
/// barely change over a clip, and a per-frame palette search (the `gif`
/// crate's `from_rgb_speed`) cost 46 ms a 640x480 frame.
struct GifSink {
    file: Option<BufWriter<File>>,
    encoder: Option<gif::Encoder<BufWriter<File>>>,
    palette: Vec<[u8; 3]>,
    /// Palette index by 15-bit colour (5 bits a channel), filled on first
    /// sight; `u16::MAX` is not yet looked up.
    lookup: Vec<u16>,
    indices: Vec<u8>,
}

/// The fixed part of the GIF palette: 8 shades each of the command arrow's
/// green, the measured arrow's orange, and grey (the overlay's text).
fn fixed_ramps() -> Vec<[u8; 3]> {
    let mut out = Vec::with_capacity(24);
    for base in [
        [25.0, 217.0, 64.0],
        [255.0, 128.0, 13.0],
        [255.0, 255.0, 255.0],
    ] {
        for k in 0..8 {
            let f = 0.3 + 0.1 * f64::from(k);
            out.push(base.map(|c: f64| (c * f).round() as u8));
        }
    }
    out
}

impl GifSink {
    fn nearest(&self, c: [u8; 3]) -> u16 {
        let d = |p: &[u8; 3]| -> i32 {
            (0..3)
                .map(|k| (i32::from(p[k]) - i32::from(c[k])).pow(2))
                .sum()
        };
        (0..self.palette.len())
            .min_by_key(|&i| d(&self.palette[i]))
            .expect("a non-empty palette") as u16
    }

    fn write(&mut self, rgb: &[u8], w: u16, h: u16, delay: u16) -> Result<(), String> {
        if self.encoder.is_none() {
            let rgba: Vec<u8> = rgb
                .chunks(3)
                .flat_map(|p| [p[0], p[1], p[2], 255])
                .collect();
            // Sample factor 10: every 10th pixel trains the palette.
            let quant = color_quant::NeuQuant::new(10, 232, &rgba);
            self.palette = quant
                .color_map_rgb()
                .chunks(3)
                .map(|c| [c[0], c[1], c[2]])
                .chain(fixed_ramps())
                .collect();
            let flat: Vec<u8> = self.palette.iter().flatten().copied().collect();
            let file = self.file.take().expect("the file until the first frame");
            let mut enc = gif::Encoder::new(file, w, h, &flat).map_err(|e| e.to_string())?;
            enc.set_repeat(gif::Repeat::Infinite)
                .map_err(|e| e.to_string())?;
            self.encoder = Some(enc);
        }
        self.indices.clear();
        for p in rgb.chunks(3) {
            let key = (usize::from(p[0] >> 3) << 10)
                | (usize::from(p[1] >> 3) << 5)
                | usize::from(p[2] >> 3);
            let mut idx = self.lookup[key];
            if idx == u16::MAX {
                // The bucket's centre, so the cached answer fits all of it.
                let c = |v: u8| (v & !7) | 4;
                idx = self.nearest([c(p[0]), c(p[1]), c(p[2])]);
                self.lookup[key] = idx;
            }
            self.indices.push(idx as u8);
        }
        let frame = gif::Frame {
            width: w,
            height: h,
            delay,
            buffer: std::borrow::Cow::Borrowed(&self.indices),
            ..Default::default()
        };
        self.encoder
            .as_mut()
            .expect("created above")
            .write_frame(&frame)
            .map_err(|e| e.to_string())
    }
}

pub struct VideoWriter {
    sink: Sink,
    format: VideoFormat,
    path: PathBuf,
    partial: PathBuf,
    width: usize,
    height: usize,
    fps: f64,
    frames: usize,
    /// GIF frame delays are whole centiseconds: the running error, so the
    /// clip's length stays right at any rate.
    gif_time_cs: f64,
    /// Renamed into place by `finish`.
    done: bool,
}

fn partial_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

impl VideoWriter {
    /// A writer of `width` x `height` RGB frames at `fps`, the format from
    /// `path`'s extension. MP4 needs even dimensions (yuv420p).
    pub fn create(path: &Path, width: usize, height: usize, fps: f64) -> Result<Self, ViewError> {
        let format = VideoFormat::from_path(path)?;
        if width == 0 || height == 0 {
            return Err(ViewError(format!(
                "{}: a {width}x{height} frame",
                path.display()
            )));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ViewError(format!(
                "{}: {fps} frames per second",
                path.display()
            )));
        }
        if format == VideoFormat::Mp4 && (!width.is_multiple_of(2) || !height.is_multiple_of(2)) {
            return Err(ViewError(format!(
                "{}: H.264 in yuv420p needs an even width and height, not {width}x{height}",
                path.display()
            )));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                ViewError(format!("cannot create the folder {}: {e}", dir.display()))
            })?;
        }
        let partial = partial_path(path);
        let unwritable =
            |e: std::io::Error| ViewError(format!("cannot write {}: {e}", partial.display()));
        let sink = match format {
            VideoFormat::Mp4 => {
                // Fail here, not at the first frame, when the folder is not
                // writable (ffmpeg's own message would come late and terse).
                File::create(&partial).map_err(unwritable)?;
                // ffmpeg's messages go to a file, not a pipe: a pipe read
                // only at the end could fill and stall ffmpeg mid-stream.
                let log_path = ffmpeg_log_path(&partial);
                let log = File::create(&log_path).map_err(unwritable)?;
                let mut child = Command::new("ffmpeg")
                    .args(["-hide_banner", "-loglevel", "error", "-y"])
                    .args(["-f", "rawvideo", "-pix_fmt", "rgb24"])
                    .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}")])
                    .args(["-i", "-"])
                    .args(["-c:v", "libx264", "-preset", "veryfast", "-crf", "23"])
                    .args([
                        "-pix_fmt",
                        "yuv420p",
                        "-movflags",
                        "+faststart",
                        "-f",
                        "mp4",
                    ])
                    .arg(&partial)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(log)
                    .spawn()
                    .map_err(|e| {
                        let _ = std::fs::remove_file(&partial);
                        let _ = std::fs::remove_file(&log_path);
                        ViewError(format!(
                            "cannot start ffmpeg for {}: {e}. MP4 encoding needs the ffmpeg \
                             program (Debian package {FFMPEG_PACKAGE}; `make setup` installs it \
                             as root); a .gif needs nothing",
                            path.display()
                        ))
                    })?;
                let stdin = child.stdin.take();
                Sink::Ffmpeg { child, stdin }
            }
            VideoFormat::Gif => {
                if u16::try_from(width).is_err() || u16::try_from(height).is_err() {
                    return Err(ViewError("GIF frames are at most 65535 px a side".into()));
                }
                let file = BufWriter::new(File::create(&partial).map_err(unwritable)?);
                Sink::Gif(Box::new(GifSink {
                    file: Some(file),
                    encoder: None,
                    palette: Vec::new(),
                    lookup: vec![u16::MAX; 1 << 15],
                    indices: Vec::with_capacity(width * height),
                }))
            }
            VideoFormat::Png => {
                File::create(&partial).map_err(unwritable)?;
                Sink::Png(None)
            }
        };
        Ok(Self {
            sink,
            format,
            path: path.to_path_buf(),
            partial,
            width,
            height,
            fps,
            frames: 0,
            gif_time_cs: 0.0,
            done: false,
        })
    }

    /// Appends one RGB frame (rows top to bottom).
    pub fn push(&mut self, rgb: &[u8]) -> Result<(), ViewError> {
        let (w, h) = (self.width, self.height);
        if rgb.len() != w * h * 3 {
            return Err(ViewError(format!(
                "a frame of {} bytes for a {w}x{h} RGB video ({} expected)",
                rgb.len(),
                w * h * 3
            )));
        }
        match &mut self.sink {
            Sink::Ffmpeg { child, stdin } => {
                let pipe = stdin
                    .as_mut()
                    .expect("ffmpeg's stdin stays open until finish");
                if let Err(e) = pipe.write_all(rgb) {
                    let _ = child.wait();
                    let msg = ffmpeg_messages(&self.partial);
                    return Err(ViewError(format!(
                        "ffmpeg stopped taking frames for {} ({e}): {msg}",
                        self.path.display()
                    )));
                }
            }
            Sink::Gif(sink) => {
                let next = ((self.frames + 1) as f64 * 100.0 / self.fps).round();
                let delay = (next - self.gif_time_cs).max(1.0) as u16;
                self.gif_time_cs += f64::from(delay);
                sink.write(rgb, w as u16, h as u16, delay)
                    .map_err(|e| ViewError(format!("GIF {}: {e}", self.partial.display())))?;
            }
            Sink::Png(first) => {
                if first.is_none() {
                    *first = Some(rgb.to_vec());
                }
            }
        }
        self.frames += 1;
        Ok(())
    }

    /// Completes the file and moves it to its name.
    pub fn finish(mut self) -> Result<VideoSummary, ViewError> {
        let sink = std::mem::replace(&mut self.sink, Sink::Png(None));
        match sink {
            Sink::Ffmpeg { mut child, stdin } => {
                drop(stdin);
                let status = child
                    .wait()
                    .map_err(|e| ViewError(format!("waiting for ffmpeg: {e}")))?;
                if !status.success() {
                    let msg = ffmpeg_messages(&self.partial);
                    return Err(ViewError(format!(
                        "ffmpeg failed on {} ({status}): {msg}",
                        self.path.display()
                    )));
                }
            }
            Sink::Gif(sink) => {
                let Some(enc) = sink.encoder else {
                    return Err(ViewError(format!(
                        "{}: no frame to save",
                        self.path.display()
                    )));
                };
                let file = enc
                    .into_inner()
                    .map_err(|e| ViewError(format!("GIF {}: {e}", self.partial.display())))?;
                file.into_inner()
                    .map_err(|e| {
                        ViewError(format!("cannot write {}: {e}", self.partial.display()))
                    })?
                    .sync_all()
                    .map_err(|e| {
                        ViewError(format!("cannot write {}: {e}", self.partial.display()))
                    })?;
            }
            Sink::Png(first) => {
                let rgb = first.ok_or_else(|| {
                    ViewError(format!("{}: no frame to save", self.path.display()))
                })?;
                write_png(&self.partial, self.width, self.height, &rgb)?;
            }
        }
        let _ = std::fs::remove_file(ffmpeg_log_path(&self.partial));
        std::fs::rename(&self.partial, &self.path).map_err(|e| {
            ViewError(format!(
                "cannot move {} to {}: {e}",
                self.partial.display(),
                self.path.display()
            ))
        })?;
        self.done = true;
        let bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
        Ok(VideoSummary {
            path: self.path.clone(),
            format: self.format,
            frames: if self.format == VideoFormat::Png {
                1
            } else {
                self.frames
            },
            width: self.width,
            height: self.height,
            fps: self.fps,
            bytes,
        })
    }
}

impl Drop for VideoWriter {
    /// An unfinished writer (an error, a panic) removes its partial file;
    /// a finished one has renamed it (and must not touch that name again:
    /// another writer may have opened it since).
    fn drop(&mut self) {
        if self.done {
            return;
        }
        if let Sink::Ffmpeg { child, stdin } = &mut self.sink {
            drop(stdin.take());
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = std::fs::remove_file(&self.partial);
        let _ = std::fs::remove_file(ffmpeg_log_path(&self.partial));
    }
}

fn ffmpeg_log_path(partial: &Path) -> PathBuf {
    let mut p = partial.as_os_str().to_owned();
    p.push(".log");
    PathBuf::from(p)
}

/// The last lines ffmpeg wrote for `partial`.
fn ffmpeg_messages(partial: &Path) -> String {
    let text = std::fs::read_to_string(ffmpeg_log_path(partial)).unwrap_or_default();
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        "no message".into()
    } else {
        lines[lines.len().saturating_sub(10)..].join("; ")
    }
}

/// `rgb` (`width` x `height`) at half the size, each pixel the mean of a
/// 2x2 block (an odd last row or column is dropped), into `out`.
pub fn downscale_half(rgb: &[u8], width: usize, height: usize, out: &mut Vec<u8>) {
    let (w2, h2) = (width / 2, height / 2);
    out.clear();
    out.reserve(w2 * h2 * 3);
    for y in 0..h2 {
        for x in 0..w2 {
            for c in 0..3 {
                let at = |dx: usize, dy: usize| {
                    u16::from(rgb[((2 * y + dy) * width + 2 * x + dx) * 3 + c])
                };
                out.push(((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8);
            }
        }
    }
}

/// Writes one RGB image as PNG.
pub fn write_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> Result<(), ViewError> {
    let err =
        |e: &dyn std::fmt::Display| ViewError(format!("cannot write {}: {e}", path.display()));
    let file = BufWriter::new(File::create(path).map_err(|e| err(&e))?);
    let mut enc = png::Encoder::new(file, width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| err(&e))?;
    w.write_image_data(rgb).map_err(|e| err(&e))?;
    w.finish().map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(w: usize, h: usize, n: usize) -> Vec<Vec<u8>> {
        (0..n)
            .map(|k| {
                (0..w * h)
                    .flat_map(|p| [(p * 7 + k * 13) as u8, (p / w * 20) as u8, 128])
                    .collect()
            })
            .collect()
    }

    #[test]
    fn gif_frames_and_size_read_back() {
        let dir = std::env::temp_dir().join(format!("randpol-view-gif-{}", std::process::id()));
        let path = dir.join("clip.gif");
        let mut w = VideoWriter::create(&path, 32, 24, 50.0).unwrap();
        assert!(partial_path(&path).exists());
        for f in frames(32, 24, 5) {
            w.push(&f).unwrap();
        }
        let s = w.finish().unwrap();
        assert_eq!((s.frames, s.width, s.height), (5, 32, 24));
        assert!(!partial_path(&path).exists());
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = opts.read_info(File::open(&path).unwrap()).unwrap();
        assert_eq!((dec.width(), dec.height()), (32, 24));
        let mut n = 0;
        let mut total_cs = 0u32;
        while let Some(f) = dec.read_next_frame().unwrap() {
            n += 1;
            total_cs += u32::from(f.delay);
        }
        assert_eq!(n, 5);
        // 5 frames at 50 fps: 10 cs in all.
        assert_eq!(total_cs, 10);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn downscale_averages_blocks() {
        // 2x2 RGB: one block, channel means 2.5 -> 3 (rounded), 10, 0.
        let rgb = [1, 10, 0, 2, 10, 0, 3, 10, 0, 4, 10, 0];
        let mut out = Vec::new();
        downscale_half(&rgb, 2, 2, &mut out);
        assert_eq!(out, vec![3, 10, 0]);
    }

    #[test]
    fn an_unfinished_writer_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("randpol-view-drop-{}", std::process::id()));
        let path = dir.join("clip.gif");
        let mut w = VideoWriter::create(&path, 8, 8, 30.0).unwrap();
        w.push(&frames(8, 8, 1)[0]).unwrap();
        let err = w.push(&[0; 5]).unwrap_err();
        assert!(err.0.contains("5 bytes for a 8x8 RGB video"), "{err}");
        drop(w);
        assert!(!path.exists() && !partial_path(&path).exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_names_and_sizes_are_refused() {
        let e = VideoWriter::create(Path::new("/tmp/x.avi"), 8, 8, 30.0)
            .err()
            .unwrap();
        assert!(e.0.contains("must end in .mp4, .gif or .png"), "{e}");
        let e = VideoWriter::create(Path::new("/tmp/x.mp4"), 9, 8, 30.0)
            .err()
            .unwrap();
        assert!(e.0.contains("even width and height"), "{e}");
        let e = VideoWriter::create(Path::new("/proc/randpol/x.gif"), 8, 8, 30.0)
            .err()
            .unwrap();
        assert!(e.0.contains("cannot"), "{e}");
    }
}
