//! The paper's looks: each method one colour and marker on every plot, each selection scheme a stroke. The report
//! toolkit draws whatever look it is given; this is the one place that maps the experiments' keys to looks.

use relight::Priority;
use report::{Marker, Series, SeriesStyle, Stroke};

use super::method::{Method, scheme_label};

/// A method's look: IsoSW blue circles, CSW vermillion squares, SH green triangles, PCA orange crosses, CPCA
/// reddish-purple pluses, brute force black diamonds without a line.
pub(crate) fn style(method: Method) -> SeriesStyle {
    match method {
        Method::IsoSw => SeriesStyle::palette(0),
        Method::Csw => SeriesStyle::palette(1),
        Method::Sh => SeriesStyle::palette(2),
        // The fourth palette colour (orange) with crosses: the diamond is brute force's.
        Method::Pca => SeriesStyle { marker: Marker::Cross, ..SeriesStyle::palette(3) },
        Method::Cpca => SeriesStyle { marker: Marker::Plus, ..SeriesStyle::palette(5) },
        Method::BruteForce => SeriesStyle {
            color: [0, 0, 0],
            marker: Marker::Diamond,
            stroke: Stroke::None,
            marker_size: 6.0,
            ..SeriesStyle::default()
        },
    }
}

/// A method's look under a selection scheme: the same colour and marker, with the scheme's stroke (the paper's
/// area-weighted priority solid, magnitude dashed and transport-weighted dotted, both hollow).
pub(crate) fn style_with(method: Method, priority: Priority) -> SeriesStyle {
    let base = style(method);
    match priority {
        Priority::Area => base,
        Priority::Magnitude => base.with_stroke(Stroke::Dashed).hollow(),
        Priority::Transport => base.with_stroke(Stroke::Dotted).hollow(),
    }
}

/// A series in a method's look and under its name.
pub(crate) fn series(method: Method, points: impl IntoIterator<Item = (f64, f64)>) -> Series {
    Series::new(method.label(), points, style(method))
}

/// A method under a selection scheme: named `IsoSW (magnitude)` and dashed or dotted, except the paper's
/// area-weighted scheme, which is the plain method.
pub(crate) fn series_with(
    method: Method,
    priority: Priority,
    points: impl IntoIterator<Item = (f64, f64)>,
) -> Series {
    let name = match priority {
        Priority::Area => method.label().to_string(),
        p => format!("{} ({})", method.label(), scheme_label(p)),
    };
    Series::new(name, points, style_with(method, priority))
}

#[cfg(test)]
mod tests;
