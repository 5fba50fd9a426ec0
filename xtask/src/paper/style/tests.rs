//! Tests of the paper's looks.

use relight::Priority;
use report::{SeriesStyle, Stroke};

use super::*;

#[test]
fn every_method_has_its_own_colour_and_marker() {
    let all = Method::ALL;
    let styles: Vec<SeriesStyle> = all.iter().map(|&m| style(m)).collect();
    for (i, a) in styles.iter().enumerate() {
        for b in &styles[i + 1..] {
            assert!(a.color != b.color && a.marker != b.marker, "{a:?} vs {b:?}");
        }
    }
}

#[test]
fn schemes_are_strokes_of_the_same_colour() {
    let looks: Vec<SeriesStyle> =
        Priority::ALL.iter().map(|&p| style_with(Method::Csw, p)).collect();
    let strokes: Vec<Stroke> = looks.iter().map(|s| s.stroke).collect();
    assert_eq!(strokes, [Stroke::Solid, Stroke::Dashed, Stroke::Dotted]);
    assert!(looks.iter().all(|s| s.color == style(Method::Csw).color));
    assert_eq!(series_with(Method::IsoSw, Priority::Area, []).name, "IsoSW");
    assert_eq!(
        series_with(Method::IsoSw, Priority::Transport, []).name,
        "IsoSW (transport-weighted)"
    );
}
