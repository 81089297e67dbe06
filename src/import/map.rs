//! ROS `map_server` maps: a YAML file (`image`, `resolution`, `origin`, `negate`,
//! `occupied_thresh`, `free_thresh`, `mode`) and its image (PGM P5/P2, or PNG).
//!
//! The YAML that `map_server` reads and `map_saver` writes is a flat mapping of scalars and
//! one flow sequence (`origin: [x, y, yaw]`); it is read here by a small strict parser (every
//! line `key: value`, comments after `#`), so that an error can name its line and key and no
//! YAML feature the format does not use is silently accepted. Thresholds follow
//! `nav2_map_server` (`map_io.cpp`): with `v` the pixel value (0–255; colour images averaged),
//! `p = (255 − v)/255` (or `v/255` with `negate`), a cell is occupied when `p >
//! occupied_thresh`, free when `p < free_thresh` and unknown in between (modes `trinary` and
//! `scale` alike: a scaled cost between the thresholds is not an obstacle but not known free
//! either); in `raw` mode `p = v/100` and `v > 100` is unknown.

use std::path::{Path, PathBuf};

use super::ImportError;
use crate::geometry::{GridObstacles, OccupancyGrid};

/// Largest map (cells) accepted: 8192 × 8192.
pub const MAX_MAP_CELLS: usize = 8192 * 8192;

/// What unknown cells (between the thresholds, or unknown in raw mode) count as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnknownCells {
    /// Obstacles: the robot never plans through unexplored space (the default).
    #[default]
    Occupied,
    /// Free space.
    Free,
}

/// `map_server`'s thresholding mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Trinary,
    Scale,
    Raw,
}

/// A map read from a `map_server` YAML file.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFile {
    /// The YAML file.
    pub yaml: PathBuf,
    /// The image file it names.
    pub image: PathBuf,
    /// Occupied cells (unknown ones as the caller chose).
    pub grid: OccupancyGrid,
    /// Cells that are unknown (whatever they were counted as).
    pub unknown_cells: usize,
}

/// Reads a `map_server` YAML file and its image into an occupancy grid; `unknown` says what
/// unknown cells count as.
///
/// # Errors
/// [`ImportError::Io`] if a file cannot be read; [`ImportError::Invalid`] naming the line
/// or key of the YAML (missing, unknown or duplicate keys, values of the wrong type or out of
/// range) or what is wrong with the image (format, header, size, truncated data).
pub fn read_map(yaml: &Path, unknown: UnknownCells) -> Result<MapFile, ImportError> {
    let text = std::fs::read_to_string(yaml).map_err(|source| ImportError::Io {
        path: yaml.to_path_buf(),
        source,
    })?;
    let keys = Keys {
        yaml,
        keys: parse_yaml(yaml, &text)?,
    };
    let header = keys.header()?;
    let image_path = {
        let p = Path::new(&header.image);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            yaml.parent().unwrap_or(Path::new(".")).join(p)
        }
    };
    let img = read_image(&image_path)?;
    if img.width == 0 || img.height == 0 {
        return Err(ImportError::invalid(
            &image_path,
            "header",
            "the image has no pixels",
        ));
    }
    let (occupied, unknown_cells) = header.cells(&img, unknown);
    Ok(MapFile {
        yaml: yaml.to_path_buf(),
        image: image_path,
        grid: OccupancyGrid {
            width: img.width,
            height: img.height,
            resolution: header.resolution,
            origin: [header.origin[0], header.origin[1]],
            yaw: header.origin[2],
            occupied,
        },
        unknown_cells,
    })
}

/// The keys of a map YAML file, read and checked.
struct Header {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: Mode,
}

impl Header {
    /// Each cell occupied or not (grid row 0 at the bottom), and the number of unknown ones.
    fn cells(&self, img: &Image, unknown: UnknownCells) -> (Vec<bool>, usize) {
        let mut occupied = vec![false; img.width * img.height];
        let mut unknown_cells = 0;
        for row in 0..img.height {
            // Image row 0 is the top of the map; grid row 0 the bottom.
            let src =
                &img.values[(img.height - 1 - row) * img.width..(img.height - row) * img.width];
            for (col, &v) in src.iter().enumerate() {
                let state = classify(
                    v,
                    img.max,
                    self.mode,
                    self.negate,
                    self.occupied_thresh,
                    self.free_thresh,
                );
                occupied[row * img.width + col] = match state {
                    Cell::Occupied => true,
                    Cell::Free => false,
                    Cell::Unknown => {
                        unknown_cells += 1;
                        unknown == UnknownCells::Occupied
                    }
                };
            }
        }
        (occupied, unknown_cells)
    }
}

/// The parsed `key: value` lines of a map YAML file, with the checks of each key.
struct Keys<'a> {
    yaml: &'a Path,
    keys: Vec<(String, usize, Value)>,
}

/// The keys a `map_server` YAML file may have.
const MAP_KEYS: [&str; 7] = [
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
];

impl Keys<'_> {
    fn get(&self, k: &str) -> Option<&(String, usize, Value)> {
        self.keys.iter().find(|(key, _, _)| key == k)
    }

    fn line(&self, k: &str) -> usize {
        self.get(k).map_or(0, |e| e.1)
    }

    fn invalid(&self, at: String, problem: impl Into<String>) -> ImportError {
        ImportError::invalid(self.yaml, at, problem)
    }

    fn missing(&self, k: &str) -> ImportError {
        self.invalid(
            format!("`{k}`"),
            "missing (a map_server YAML needs image, resolution and origin)",
        )
    }

    /// Every key checked, with the defaults of the optional ones.
    fn header(&self) -> Result<Header, ImportError> {
        if let Some((k, line, _)) = self
            .keys
            .iter()
            .find(|(k, _, _)| !MAP_KEYS.contains(&k.as_str()))
        {
            return Err(self.invalid(
                format!("line {line}"),
                format!("unknown key `{k}`, expected one of {}", MAP_KEYS.join(", ")),
            ));
        }
        let image = match self.get("image") {
            Some((_, _, Value::Scalar(s))) if !s.is_empty() => s.clone(),
            Some((_, line, _)) => {
                return Err(self.invalid(format!("line {line}: `image`"), "expected a file name"))
            }
            None => return Err(self.missing("image")),
        };
        let resolution = self.number("resolution", None)?;
        if resolution <= 0.0 {
            return Err(self.invalid(
                format!("line {}: `resolution`", self.line("resolution")),
                format!("must be > 0 (m per cell), got {resolution}"),
            ));
        }
        let origin = self.origin()?;
        let negate = self.negate()?;
        let occupied_thresh = self.number("occupied_thresh", Some(0.65))?;
        let free_thresh = self.number("free_thresh", Some(0.25))?;
        for (k, v) in [
            ("occupied_thresh", occupied_thresh),
            ("free_thresh", free_thresh),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(self.invalid(
                    format!("line {}: `{k}`", self.line(k)),
                    format!("must lie in [0, 1], got {v}"),
                ));
            }
        }
        if free_thresh >= occupied_thresh {
            return Err(self.invalid(
                format!("line {}: `free_thresh`", self.line("free_thresh")),
                format!("must be below occupied_thresh = {occupied_thresh}, got {free_thresh}"),
            ));
        }
        Ok(Header {
            image,
            resolution,
            origin,
            negate,
            occupied_thresh,
            free_thresh,
            mode: self.mode()?,
        })
    }

    /// A finite number; `default` when the key is absent (else it is missing).
    fn number(&self, k: &str, default: Option<f64>) -> Result<f64, ImportError> {
        match self.get(k) {
            Some((_, line, Value::Scalar(s))) => s
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    self.invalid(
                        format!("line {line}: `{k}`"),
                        format!("expected a number, got `{s}`"),
                    )
                }),
            Some((_, line, Value::List(_))) => Err(self.invalid(
                format!("line {line}: `{k}`"),
                "expected a number, got a list",
            )),
            None => default.ok_or_else(|| self.missing(k)),
        }
    }

    /// `origin: [x, y, yaw]` (a missing yaw is 0).
    fn origin(&self) -> Result<[f64; 3], ImportError> {
        match self.get("origin") {
            Some((_, line, Value::List(items))) => {
                if items.len() != 3 && items.len() != 2 {
                    return Err(self.invalid(
                        format!("line {line}: `origin`"),
                        format!("expected [x, y, yaw], got {} entries", items.len()),
                    ));
                }
                let mut v = [0.0; 3];
                for (i, s) in items.iter().enumerate() {
                    v[i] = s
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            self.invalid(
                                format!("line {line}: `origin[{i}]`"),
                                format!("expected a number, got `{s}`"),
                            )
                        })?;
                }
                Ok(v)
            }
            Some((_, line, Value::Scalar(s))) => Err(self.invalid(
                format!("line {line}: `origin`"),
                format!("expected [x, y, yaw], got `{s}`"),
            )),
            None => Err(self.missing("origin")),
        }
    }

    fn negate(&self) -> Result<bool, ImportError> {
        match self.get("negate") {
            None => Ok(false),
            Some((_, line, Value::Scalar(s))) => match s.as_str() {
                "0" | "false" | "False" => Ok(false),
                "1" | "true" | "True" => Ok(true),
                _ => Err(self.invalid(
                    format!("line {line}: `negate`"),
                    format!("expected 0 or 1, got `{s}`"),
                )),
            },
            Some((_, line, _)) => {
                Err(self.invalid(format!("line {line}: `negate`"), "expected 0 or 1"))
            }
        }
    }

    fn mode(&self) -> Result<Mode, ImportError> {
        match self.get("mode") {
            None => Ok(Mode::Trinary),
            Some((_, line, Value::Scalar(s))) => match s.as_str() {
                "trinary" => Ok(Mode::Trinary),
                "scale" => Ok(Mode::Scale),
                "raw" => Ok(Mode::Raw),
                _ => Err(self.invalid(
                    format!("line {line}: `mode`"),
                    format!("expected trinary, scale or raw, got `{s}`"),
                )),
            },
            Some((_, line, _)) => Err(self.invalid(
                format!("line {line}: `mode`"),
                "expected trinary, scale or raw",
            )),
        }
    }
}

/// The map's occupied cells as convex obstacle pieces, simplified by at most `tolerance`
/// (m); see [`OccupancyGrid::obstacles`].
///
/// # Errors
/// [`ImportError::Invalid`] naming the YAML file if the geometry fails.
pub fn map_obstacles(map: &MapFile, tolerance: f64) -> Result<GridObstacles, ImportError> {
    map.grid
        .obstacles(tolerance)
        .map_err(|e| ImportError::invalid(&map.yaml, "occupied cells", e.to_string()))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Cell {
    Occupied,
    Free,
    Unknown,
}

fn classify(v: u16, max: u16, mode: Mode, negate: bool, occ_th: f64, free_th: f64) -> Cell {
    let p = match mode {
        Mode::Raw => {
            if v > 100 {
                return Cell::Unknown;
            }
            f64::from(v) / 100.0
        }
        Mode::Trinary | Mode::Scale => {
            let x = f64::from(v) / f64::from(max.max(1));
            if negate {
                x
            } else {
                1.0 - x
            }
        }
    };
    if p > occ_th {
        Cell::Occupied
    } else if p < free_th {
        Cell::Free
    } else {
        Cell::Unknown
    }
}

/// A YAML value: a scalar (quotes removed) or a flow sequence of scalars.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Scalar(String),
    List(Vec<String>),
}

/// `(key, line, value)` for every `key: value` line.
fn parse_yaml(file: &Path, text: &str) -> Result<Vec<(String, usize, Value)>, ImportError> {
    let mut out: Vec<(String, usize, Value)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = strip_comment(raw);
        let content = content.trim_end();
        if content.trim().is_empty() || content.trim() == "---" {
            continue;
        }
        if content.starts_with(' ') || content.starts_with('\t') {
            return Err(ImportError::invalid(
                file,
                format!("line {line}"),
                "indented line: a map_server YAML is a flat list of `key: value` lines",
            ));
        }
        let Some((key, value)) = content.split_once(':') else {
            return Err(ImportError::invalid(
                file,
                format!("line {line}"),
                format!("expected `key: value`, got `{}`", content.trim()),
            ));
        };
        let key = key.trim().to_string();
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(ImportError::invalid(
                file,
                format!("line {line}"),
                format!("invalid key `{key}`"),
            ));
        }
        if let Some((_, first, _)) = out.iter().find(|(k, _, _)| *k == key) {
            return Err(ImportError::invalid(
                file,
                format!("line {line}"),
                format!("duplicate key `{key}` (first on line {first})"),
            ));
        }
        let value = value.trim();
        let v = if let Some(inner) = value.strip_prefix('[') {
            let Some(inner) = inner.strip_suffix(']') else {
                return Err(ImportError::invalid(
                    file,
                    format!("line {line}: `{key}`"),
                    "unclosed `[`",
                ));
            };
            let items: Vec<String> = if inner.trim().is_empty() {
                vec![]
            } else {
                inner.split(',').map(|s| unquote(s.trim())).collect()
            };
            Value::List(items)
        } else {
            Value::Scalar(unquote(value))
        };
        out.push((key, line, v));
    }
    Ok(out)
}

fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') => return &line[..i],
            _ => {}
        }
    }
    line
}

fn unquote(s: &str) -> String {
    let s = s.trim();
    for q in ['"', '\''] {
        if let Some(inner) = s.strip_prefix(q).and_then(|r| r.strip_suffix(q)) {
            return inner.to_string();
        }
    }
    s.to_string()
}

/// A grey image: values row by row from the top, and the largest possible value.
struct Image {
    width: usize,
    height: usize,
    max: u16,
    values: Vec<u16>,
}

fn read_image(path: &Path) -> Result<Image, ImportError> {
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if bytes.starts_with(b"\x89PNG") {
        return read_png(path, &bytes);
    }
    read_pgm(path, &bytes)
}

/// PGM (netpbm): `P5` binary or `P2` ASCII, 8- or 16-bit, header comments allowed.
fn read_pgm(path: &Path, bytes: &[u8]) -> Result<Image, ImportError> {
    let magic = bytes.get(..2).unwrap_or_default();
    let ascii = match magic {
        b"P5" => false,
        b"P2" => true,
        _ => {
            return Err(ImportError::invalid(
                path,
                "header",
                format!(
                    "not a PGM image (magic number {:?}, expected P5 or P2) nor a PNG",
                    String::from_utf8_lossy(magic)
                ),
            ))
        }
    };
    // Three header numbers after the magic: width, height, maxval; `#` comments to the end
    // of a line; then exactly one whitespace byte before binary data.
    let mut pos = 2;
    let mut header = [0usize; 3];
    for (k, name) in ["width", "height", "maxval"].iter().enumerate() {
        loop {
            match bytes.get(pos) {
                Some(b'#') => {
                    while bytes.get(pos).is_some_and(|&b| b != b'\n') {
                        pos += 1;
                    }
                }
                Some(b) if b.is_ascii_whitespace() => pos += 1,
                _ => break,
            }
        }
        let start = pos;
        while bytes.get(pos).is_some_and(u8::is_ascii_digit) {
            pos += 1;
        }
        let text = std::str::from_utf8(&bytes[start..pos]).unwrap_or_default();
        header[k] = text.parse().map_err(|_| {
            ImportError::invalid(
                path,
                "header",
                format!("expected the {name} as a number at byte {start}"),
            )
        })?;
    }
    let [width, height, max] = header;
    if width == 0 || height == 0 {
        return Err(ImportError::invalid(
            path,
            "header",
            format!("width and height must be positive, got {width} × {height}"),
        ));
    }
    if width.saturating_mul(height) > MAX_MAP_CELLS {
        return Err(ImportError::invalid(
            path,
            "header",
            format!("{width} × {height} cells exceed the limit {MAX_MAP_CELLS} (the compile-time constant slap::import::MAX_MAP_CELLS)"),
        ));
    }
    if !(1..=65535).contains(&max) {
        return Err(ImportError::invalid(
            path,
            "header",
            format!("maxval must lie in 1..=65535, got {max}"),
        ));
    }
    let n = width * height;
    let values: Vec<u16> = if ascii {
        let text = std::str::from_utf8(&bytes[pos..])
            .map_err(|_| ImportError::invalid(path, "data", "P2 data is not ASCII text"))?;
        let v: Vec<u16> = text
            .split_ascii_whitespace()
            .take(n)
            .map(|t| t.parse::<u16>())
            .collect::<Result<_, _>>()
            .map_err(|_| {
                ImportError::invalid(
                    path,
                    "data",
                    "P2 data holds something that is not a pixel value",
                )
            })?;
        v
    } else {
        pos += 1; // the single whitespace byte after maxval
        let bpp = if max > 255 { 2 } else { 1 };
        let data = bytes.get(pos..).unwrap_or_default();
        if data.len() < n * bpp {
            return Err(ImportError::invalid(
                path,
                "data",
                format!(
                    "truncated: {width} × {height} pixels need {} bytes, the file has {}",
                    n * bpp,
                    data.len()
                ),
            ));
        }
        if bpp == 1 {
            data[..n].iter().map(|&b| u16::from(b)).collect()
        } else {
            data[..2 * n]
                .chunks_exact(2)
                .map(|c| u16::from_be_bytes([c[0], c[1]]))
                .collect()
        }
    };
    if values.len() < n {
        return Err(ImportError::invalid(
            path,
            "data",
            format!("truncated: {n} pixels needed, {} found", values.len()),
        ));
    }
    if let Some(v) = values.iter().find(|&&v| usize::from(v) > max) {
        return Err(ImportError::invalid(
            path,
            "data",
            format!("pixel value {v} exceeds maxval {max}"),
        ));
    }
    Ok(Image {
        width,
        height,
        max: max as u16,
        values,
    })
}

/// PNG: grey, grey + alpha, RGB or RGBA, 8 or 16 bits; colours are averaged, alpha ignored.
fn read_png(path: &Path, bytes: &[u8]) -> Result<Image, ImportError> {
    let bad = |e: png::DecodingError| ImportError::invalid(path, "png", e.to_string());
    let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(bad)?;
    let (w, h) = {
        let info = reader.info();
        (info.width as usize, info.height as usize)
    };
    if w.saturating_mul(h) > MAX_MAP_CELLS {
        return Err(ImportError::invalid(
            path,
            "png",
            format!("{w} × {h} pixels exceed the limit {MAX_MAP_CELLS}"),
        ));
    }
    let mut buf = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut buf).map_err(bad)?;
    let channels = frame.color_type.samples();
    let colour = match frame.color_type {
        png::ColorType::GrayscaleAlpha => 1,
        png::ColorType::Rgba => 3,
        _ => channels,
    };
    let sixteen = frame.bit_depth == png::BitDepth::Sixteen;
    let bytes_per = if sixteen { 2 } else { 1 };
    let max: u16 = if sixteen { 65535 } else { 255 };
    let data = &buf[..frame.buffer_size()];
    let mut values = Vec::with_capacity(w * h);
    for px in data.chunks_exact(channels * bytes_per).take(w * h) {
        let sample = |c: usize| -> u32 {
            if sixteen {
                u32::from(u16::from_be_bytes([px[2 * c], px[2 * c + 1]]))
            } else {
                u32::from(px[c])
            }
        };
        let sum: u32 = (0..colour).map(sample).sum();
        values.push((sum / colour as u32) as u16);
    }
    Ok(Image {
        width: w,
        height: h,
        max,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scratch directory, removed when the test ends (kept when it fails, to look at).
    struct Scratch(PathBuf);

    impl std::ops::Deref for Scratch {
        type Target = PathBuf;
        fn deref(&self) -> &PathBuf {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            if !std::thread::panicking() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    fn dir(tag: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("slap-map-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }

    #[test]
    fn thresholds_follow_map_server() {
        // negate 0: p = (255 − v)/255.
        assert_eq!(
            classify(0, 255, Mode::Trinary, false, 0.65, 0.196),
            Cell::Occupied
        );
        assert_eq!(
            classify(254, 255, Mode::Trinary, false, 0.65, 0.196),
            Cell::Free
        );
        assert_eq!(
            classify(205, 255, Mode::Trinary, false, 0.65, 0.196),
            Cell::Unknown
        );
        assert_eq!(
            classify(0, 255, Mode::Trinary, true, 0.65, 0.196),
            Cell::Free
        );
        assert_eq!(
            classify(100, 255, Mode::Raw, false, 0.65, 0.25),
            Cell::Occupied
        );
        assert_eq!(
            classify(255, 255, Mode::Raw, false, 0.65, 0.25),
            Cell::Unknown
        );
    }

    #[test]
    fn a_small_map_round_trips() {
        let d = dir("small");
        // 3 × 2 image, top row: black white grey; bottom: white white black.
        let mut pgm = b"P5\n# a comment\n3 2\n255\n".to_vec();
        pgm.extend_from_slice(&[0, 254, 205, 254, 254, 0]);
        std::fs::write(d.join("m.pgm"), pgm).unwrap();
        std::fs::write(
            d.join("m.yaml"),
            "image: m.pgm\nresolution: 0.5\norigin: [1.0, -1.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196 # comment\n",
        )
        .unwrap();
        let m = read_map(&d.join("m.yaml"), UnknownCells::Free).unwrap();
        assert_eq!((m.grid.width, m.grid.height), (3, 2));
        // Grid row 0 is the image's bottom row.
        assert_eq!(
            m.grid.occupied,
            vec![false, false, true, true, false, false]
        );
        assert_eq!(m.unknown_cells, 1);
        let m = read_map(&d.join("m.yaml"), UnknownCells::Occupied).unwrap();
        assert!(m.grid.occupied[5]);
        assert_eq!(m.grid.to_world(1.0, 1.0), [1.5, -0.5]);
    }

    #[test]
    fn errors_name_the_line_and_key() {
        let d = dir("errors");
        std::fs::write(d.join("m.pgm"), b"P5\n2 2\n255\n\x00\x00\x00\x00").unwrap();
        let case = |yaml: &str| -> String {
            std::fs::write(d.join("e.yaml"), yaml).unwrap();
            read_map(&d.join("e.yaml"), UnknownCells::Occupied)
                .unwrap_err()
                .to_string()
        };
        let e = case("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\n");
        assert!(
            e.contains("line 2: `resolution`") && e.contains("must be > 0"),
            "{e}"
        );
        let e = case("image: m.pgm\nresolution: 0.05\n");
        assert!(e.contains("`origin`") && e.contains("missing"), "{e}");
        let e = case("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nfree_thresh: 0.9\n");
        assert!(
            e.contains("line 4: `free_thresh`") && e.contains("below occupied_thresh"),
            "{e}"
        );
        let e = case("image: m.pgm\nresolution: 0.05\norigin: [0, zero, 0]\n");
        assert!(e.contains("`origin[1]`"), "{e}");
        let e = case("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
        assert!(
            e.contains("missing.pgm") && e.contains("No such file"),
            "{e}"
        );
        let e = case("image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nsize: 3\n");
        assert!(
            e.contains("line 4") && e.contains("unknown key `size`"),
            "{e}"
        );
        let e = case("image: m.pgm\nimage: m.pgm\n");
        assert!(e.contains("line 2") && e.contains("duplicate key"), "{e}");
        std::fs::write(d.join("t.pgm"), b"P5\n4 4\n255\n\x00\x00").unwrap();
        let e = case("image: t.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
        assert!(e.contains("t.pgm") && e.contains("truncated"), "{e}");
        std::fs::write(d.join("x.pgm"), b"P6\n4 4\n255\n").unwrap();
        let e = case("image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n");
        assert!(e.contains("not a PGM image"), "{e}");
    }
}
