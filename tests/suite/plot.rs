//! PNG output of `sphereshape::plot`: files exist, decode, have the requested size, carry every
//! series' colour and rendered text; bad input is an error, not a panic.

use sphereshape::plot::{
    bin_counts, BarChart, BarLayout, LegendPosition, LineChart, LineSeries, PlotError,
};
use std::path::Path;

/// Decoded RGB image.
struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Image {
    fn read(path: &Path) -> Image {
        let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
        Self::decode(file)
    }

    fn from_bytes(bytes: &[u8]) -> Image {
        Self::decode(std::io::Cursor::new(bytes.to_vec()))
    }

    fn decode<R: std::io::BufRead + std::io::Seek>(r: R) -> Image {
        let mut reader = png::Decoder::new(r).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        buf.truncate(info.buffer_size());
        Image {
            width: info.width,
            height: info.height,
            rgb: buf,
        }
    }

    fn pixels(&self) -> impl Iterator<Item = [u8; 3]> + '_ {
        self.rgb.chunks_exact(3).map(|p| [p[0], p[1], p[2]])
    }

    fn count(&self, colour: [u8; 3]) -> usize {
        self.pixels().filter(|&p| p == colour).count()
    }

    /// Pixels of the rows `y0..y1` that are clearly not white (text, lines, ...).
    fn ink_in_rows(&self, y0: u32, y1: u32) -> usize {
        let w = self.width as usize * 3;
        self.rgb[y0 as usize * w..y1 as usize * w]
            .chunks_exact(3)
            .filter(|p| p.iter().any(|&c| c < 200))
            .count()
    }

    fn distinct_colours(&self) -> usize {
        let mut v: Vec<[u8; 3]> = self.pixels().collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    }
}

fn three_curves() -> LineChart {
    let mut c = LineChart::new("Convergence");
    c.x_label = "sweep".into();
    c.y_label = "energy".into();
    c.log_y = true;
    for (k, name) in ["log2", "stretch", "conformal"].iter().enumerate() {
        let pts = (0..30)
            .map(|i| {
                (
                    i as f64,
                    (k as f64 + 1.0) * (1.0 + 10.0 * (-(i as f64) / 5.0).exp()),
                )
            })
            .collect();
        let mut s = LineSeries::new(*name, pts);
        s.markers = vec![0, 10, 20];
        s.dashed = k == 2;
        c.series.push(s);
    }
    c
}

#[test]
fn line_chart_png_has_the_size_and_every_series_colour() {
    let d = crate::common::tmpdir("plot", "line");
    let path = d.join("curves.png");
    let c = three_curves();
    c.write_png(&path, 640, 420).unwrap();
    let img = Image::read(&path);
    assert_eq!((img.width, img.height), (640, 420));
    assert!(img.distinct_colours() > 10, "{}", img.distinct_colours());
    for i in 0..c.series.len() {
        let n = img.count(c.color_of(i));
        assert!(n > 100, "series {i} colour {:?}: {n} pixels", c.color_of(i));
    }
    // Nothing but the PNG is left in the folder (the temporary file was renamed).
    let names: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("curves.png")]);
}

#[test]
fn explicit_series_colour_is_used() {
    let mut c = LineChart::new("");
    let mut s = LineSeries::new("only", vec![(0.0, 0.0), (1.0, 1.0)]);
    s.color = Some([1, 2, 250]);
    c.series.push(s);
    let img = Image::from_bytes(&c.render_png(300, 200).unwrap());
    assert!(img.count([1, 2, 250]) > 100);
    assert_eq!(img.count(sphereshape::plot::palette(0)), 0);
}

#[test]
fn title_text_is_rendered_with_the_embedded_font() {
    // The same chart with and without a title: only the titled one has ink in the band where the
    // caption goes (above the plotting area), and that ink is anti-aliased glyph edges (grey
    // levels), not a filled box.
    let mut c = three_curves();
    c.title = "Title text WWW".into();
    let titled = Image::from_bytes(&c.render_png(500, 400).unwrap());
    c.title = String::new();
    let untitled = Image::from_bytes(&c.render_png(500, 400).unwrap());
    let band = (12, 34);
    let ink = titled.ink_in_rows(band.0, band.1);
    assert!(ink > 150, "title ink {ink}");
    assert_eq!(untitled.ink_in_rows(band.0, band.1), 0);
    let greys = titled.rgb[band.0 as usize * 1500..band.1 as usize * 1500]
        .chunks_exact(3)
        .filter(|p| p[0] == p[1] && p[1] == p[2] && p[0] > 30 && p[0] < 220)
        .count();
    assert!(greys > 20, "anti-aliased glyph pixels {greys}");
    // Boxes would fill most of the band around the text; glyphs leave most of it white.
    assert!(ink < 500 * 22 / 4, "title ink {ink}");
}

#[test]
fn min_angle_histograms_grouped_and_overlaid() {
    let d = crate::common::tmpdir("plot", "hist");
    let edges: Vec<f64> = (0..=12).map(|i| 5.0 * i as f64).collect();
    let a: Vec<f64> = (0..500)
        .map(|i| 20.0 + 40.0 * ((i * 37 % 500) as f64 / 500.0))
        .collect();
    let b: Vec<f64> = (0..500)
        .map(|i| 5.0 + 50.0 * ((i * 11 % 500) as f64 / 500.0))
        .collect();
    let ca = bin_counts(&a, &edges, true).unwrap();
    let cb = bin_counts(&b, &edges, true).unwrap();
    assert!((ca.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for layout in [BarLayout::Grouped, BarLayout::Overlaid] {
        let mut h = BarChart::histogram(
            "Minimum angles",
            &edges,
            &[("log2", ca.as_slice()), ("stretch", cb.as_slice())],
        );
        h.layout = layout;
        h.x_label = "min angle (degrees)".into();
        h.y_label = "fraction of triangles".into();
        h.legend = LegendPosition::UpperLeft;
        let path = d.join(format!("{layout:?}.png"));
        h.write_png(&path, 700, 400).unwrap();
        let img = Image::read(&path);
        assert_eq!((img.width, img.height), (700, 400));
        for i in 0..2 {
            let n = img.count(h.color_of(i));
            assert!(n > 200, "{layout:?} series {i}: {n} pixels");
        }
    }
}

#[test]
fn category_bars_with_long_names_render() {
    let names = [
        "symmetric_dirichlet/exp/none",
        "log2/exp/50",
        "stretch/chord/none",
    ];
    let c = BarChart::categories(
        "final energy",
        &names,
        &[("spot", &[1.0, 2.0, 3.0]), ("hand", &[2.0, 1.0, 0.5])],
    );
    let path = crate::common::tmpdir("plot", "categories").join("categories.png");
    c.write_png(&path, 500, 450).unwrap();
    let img = Image::read(&path);
    assert_eq!((img.width, img.height), (500, 450));
    assert!(img.count(c.color_of(0)) > 200 && img.count(c.color_of(1)) > 200);
}

#[test]
fn bad_input_is_an_error_and_writes_nothing() {
    let d = crate::common::tmpdir("plot", "bad");
    let path = d.join("bad.png");
    let mut c = three_curves();
    c.series[1].points[7].1 = f64::NAN;
    match c.write_png(&path, 400, 300) {
        Err(PlotError::NonFinite { series, index, .. }) => {
            assert_eq!((series.as_str(), index), ("stretch", 7))
        }
        other => panic!("{other:?}"),
    }
    assert!(!path.exists());
    assert!(matches!(
        LineChart::new("empty").write_png(&path, 400, 300),
        Err(PlotError::Empty(_))
    ));
    let h = BarChart::histogram("h", &[0.0, 1.0], &[("inf", &[f64::INFINITY])]);
    assert!(matches!(
        h.write_png(&path, 400, 300),
        Err(PlotError::NonFinite { index: 0, .. })
    ));
    assert!(matches!(
        three_curves().write_png(&path, 10, 300),
        Err(PlotError::Size { .. })
    ));
    assert!(!path.exists());
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
}

#[test]
fn unwritable_target_is_an_io_error() {
    let d = crate::common::tmpdir("plot", "io");
    let path = d.join("no_such_dir").join("x.png");
    assert!(matches!(
        three_curves().write_png(&path, 400, 300),
        Err(PlotError::Io(_))
    ));
}

#[test]
fn scatter_chart_png_has_every_series_colour_and_refuses_bad_points() {
    use sphereshape::plot::{Marker, ScatterChart, ScatterSeries};
    let d = crate::common::tmpdir("plot", "scatter");
    let mut c = ScatterChart::new("Pareto front");
    c.x_label = "log2 energy".into();
    c.y_label = "Hausdorff %".into();
    let mut grey = ScatterSeries::new(
        "dominated",
        (0..20)
            .map(|i| (0.3 + 0.01 * i as f64, 0.5 - 0.01 * i as f64))
            .collect(),
    );
    grey.color = Some([150, 150, 150]);
    let mut front = ScatterSeries::new("front", vec![(0.3, 0.3), (0.35, 0.25), (0.4, 0.2)]);
    front.labels = vec!["1".into(), "2".into(), "3".into()];
    let mut ring = ScatterSeries::new("default", vec![(0.35, 0.25)]);
    ring.marker = Marker::Ring;
    ring.size = 9;
    c.series = vec![grey, front, ring];
    let path = d.join("scatter.png");
    c.write_png(&path, 640, 420).unwrap();
    let img = Image::read(&path);
    assert_eq!((img.width, img.height), (640, 420));
    for i in 0..c.series.len() {
        let n = img.count(c.color_of(i));
        assert!(n > 40, "series {i} colour {:?}: {n} pixels", c.color_of(i));
    }
    // A NaN point is an error naming the series and index, and nothing is written.
    c.series[1].points[2].1 = f64::NAN;
    let bad = d.join("bad.png");
    match c.write_png(&bad, 640, 420) {
        Err(PlotError::NonFinite { series, index, .. }) => {
            assert_eq!((series.as_str(), index), ("front", 2))
        }
        other => panic!("{other:?}"),
    }
    assert!(!bad.exists());
}

/// The MDS map of the study of 11 horses and 10 cats (K level 5, registered; the coordinates
/// of its summary.json to 4 decimals): name, group, MDS 1, MDS 2.
const HORSES_CATS_MDS: [(&str, usize, f64, f64); 21] = [
    ("horse-01", 0, -0.1404, 0.0634),
    ("horse-02", 0, -0.0884, -0.0437),
    ("horse-03", 0, -0.1083, -0.0349),
    ("horse-04", 0, -0.1003, -0.0680),
    ("horse-05", 0, -0.0948, -0.1285),
    ("horse-06", 0, -0.1112, -0.1087),
    ("horse-07", 0, -0.1241, 0.0456),
    ("horse-08", 0, -0.1830, -0.0504),
    ("horse-09", 0, 0.0345, 0.0165),
    ("horse-10", 0, -0.0376, -0.0941),
    ("horse_ref", 0, -0.1214, -0.1011),
    ("cat-01", 1, -0.1508, 0.4551),
    ("cat-02", 1, 0.1331, 0.1065),
    ("cat-03", 1, -0.0440, -0.1304),
    ("cat-04", 1, 0.3669, -0.0021),
    ("cat-05", 1, -0.1805, 0.0957),
    ("cat-06", 1, -0.1488, 0.0818),
    ("cat-07", 1, 0.5508, 0.1752),
    ("cat-08", 1, 0.2973, -0.1284),
    ("cat-09", 1, 0.2715, -0.1103),
    ("cat-reference", 1, -0.0205, -0.0391),
];

fn mds_chart(points: &[(&str, usize, f64, f64)]) -> sphereshape::plot::ScatterChart {
    use sphereshape::plot::{ScatterChart, ScatterSeries};
    let mut sc = ScatterChart::new("Classical MDS of the distances, 2 groups");
    sc.x_label = "MDS 1".into();
    sc.y_label = "MDS 2".into();
    for (g, name) in ["horses (11)", "cats (10)"].iter().enumerate() {
        let members: Vec<_> = points.iter().filter(|p| p.1 == g).collect();
        let mut s = ScatterSeries::new(*name, members.iter().map(|p| (p.2, p.3)).collect());
        s.labels = members.iter().map(|p| p.0.to_string()).collect();
        sc.series.push(s);
    }
    sc.legend = LegendPosition::UpperRight;
    sc
}

#[test]
fn scatter_labels_overlap_no_label_no_marker_and_no_legend() {
    let sc = mds_chart(&HORSES_CATS_MDS);
    // A cramped size: no two labels overlap (a label may touch a crowded marker).
    let l = sc.layout(600, 450).unwrap();
    assert_eq!(l.label_overlaps(), 0, "{:#?}", l.labels);
    // The study's size (900 by 700): nothing overlaps.
    {
        let (w, h) = (900, 700);
        let l = sc.layout(w, h).unwrap();
        assert_eq!(l.labels.len(), 21);
        assert_eq!(l.label_overlaps(), 0, "{w}x{h}: {:#?}", l.labels);
        assert_eq!(l.marker_overlaps(), 0, "{w}x{h}");
        let legend = l.legend.unwrap();
        for b in &l.labels {
            assert_eq!(overlap_area(b.rect, legend), 0, "{b:?}");
            // Inside the plot.
            assert_eq!(
                overlap_area(b.rect, l.plot),
                i64::from(b.rect[2]) * i64::from(b.rect[3]),
                "{b:?}"
            );
        }
    }
    // The old placement (every label at the upper right of its point) collided: horse-05
    // and horse-10's, cat-05 and cat-06's boxes at those offsets overlap, so the test above
    // is not trivially met. Measured from the layout's own boxes: the same text sizes at the
    // fixed offset.
    let l = sc.layout(900, 700).unwrap();
    let fixed: Vec<[i32; 4]> = l
        .labels
        .iter()
        .map(|b| [b.anchor.0 + 7, b.anchor.1 - 19, b.rect[2], b.rect[3]])
        .collect();
    let collisions = (0..fixed.len())
        .flat_map(|i| (i + 1..fixed.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| overlap_area(fixed[i], fixed[j]) > 0)
        .count();
    eprintln!("fixed upper-right offsets: {collisions} overlapping pairs of labels");
    assert!(collisions >= 2, "{collisions}");
    // The picture still renders, with the legend.
    let png = sc.render_png(900, 700).unwrap();
    assert_eq!(&png[1..4], b"PNG");
}

/// Overlapping area of two boxes (left, top, width, height), pixels², written here apart from
/// the chart's own placement code.
fn overlap_area(a: [i32; 4], b: [i32; 4]) -> i64 {
    let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let h = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    i64::from(w.max(0)) * i64::from(h.max(0))
}
