//! The arc-size check an SVG document passes before `usvg` sees it.
//!
//! `usvg` turns every elliptical arc (a `<circle>`, an `<ellipse>`, a
//! `<rect>`'s rounded corners, a path's `A` command) into cubic Béziers with
//! `kurbo` at a fixed tolerance of 0.1 user units, which takes
//! `(11.2 r)^(1/6)` pieces a full turn for a radius `r` in user units: 50 for
//! `r = 10^9`, 1.5 M for `r = 9e35` (fuzzing's `slow-huge-circle-8s`, a
//! 600-byte file: 160 ms and 40 MB inside `usvg`, before fragtex's own
//! caps apply). A hundred such circles would take gigabytes. So every number
//! an arc's radius can come from is bounded first, and a document past the
//! bound is refused with the element and attribute named:
//!
//! - `r`, `rx`, `ry` (any unit or a percentage) and the arc radii of `d`;
//! - `width`, `height` and `viewBox` of `<svg>`, `<symbol>` and `<use>`:
//!   the base of percentages;
//! - the CSS declarations of `r`, `rx`, `ry` and `d` (`style` attributes
//!   and `<style>` elements), which set the same properties.
//!
//! With every such number within [`MAX_ARC_NUMBER`], a radius stays below
//! about 10^16 user units (a percentage of a viewport), under 500 pieces a
//! turn. Not bounded: `em` units under nested relative `font-size`s, which
//! multiply down the tree.

use usvg::roxmltree;

/// Largest magnitude of a number an arc's radius may come from (user units,
/// or percent). Far beyond any drawing's coordinates: a kilometre at a
/// micrometre per unit.
pub const MAX_ARC_NUMBER: f64 = 1.0e9;

/// `Err(reason)` naming the first element and attribute whose number exceeds
/// [`MAX_ARC_NUMBER`] (or is not finite).
pub fn check(doc: &roxmltree::Document) -> Result<(), String> {
    let bad = |v: f64| v.is_nan() || v.abs() > MAX_ARC_NUMBER;
    let refuse = |tag: &str, what: &str, v: f64| {
        Err(format!(
            "<{tag}> {what}: {v:e} is beyond {MAX_ARC_NUMBER:e}; arcs that large \
             expand to millions of curve pieces"
        ))
    };
    for node in doc.descendants().filter(|n| n.is_element()) {
        let tag = node.tag_name().name();
        // SVG's own attributes have no namespace (`sodipodi:rx` is not `rx`)
        for a in node.attributes().filter(|a| a.namespace().is_none()) {
            let name = a.name();
            let found = match name {
                "r" | "rx" | "ry" => numbers(a.value()).find(|&v| bad(v)),
                "width" | "height" | "viewBox" if matches!(tag, "svg" | "symbol" | "use") => {
                    numbers(a.value()).find(|&v| bad(v))
                }
                "d" => arc_radii(a.value()).find(|&v| bad(v)),
                "style" => css_arc_numbers(a.value()).find(|&v| bad(v)),
                _ => None,
            };
            if let Some(v) = found {
                return refuse(tag, name, v);
            }
        }
        if tag == "style" {
            for text in node.children().filter_map(|c| c.text()) {
                if let Some(v) = css_arc_numbers(text).find(|&v| bad(v)) {
                    return refuse(tag, "CSS", v);
                }
            }
        }
    }
    Ok(())
}

/// The radii of a path's arcs, up to its first syntax error (where `usvg`
/// stops drawing it too).
fn arc_radii(d: &str) -> impl Iterator<Item = f64> + '_ {
    svgtypes::PathParser::from(d)
        .map_while(|s| s.ok())
        .filter_map(|s| match s {
            svgtypes::PathSegment::EllipticalArc { rx, ry, .. } => Some([rx, ry]),
            _ => None,
        })
        .flatten()
}

/// The numbers of the CSS declarations that can set an arc's radius
/// (`r`, `rx`, `ry`, and `d`, whose numbers are all taken), in a `style`
/// attribute or a style sheet: declarations are split at `;`, `{` and `}`,
/// so a selector before `{` is not read as one.
fn css_arc_numbers(css: &str) -> impl Iterator<Item = f64> + '_ {
    css.split([';', '{', '}'])
        .filter_map(|decl| decl.split_once(':'))
        .filter(|(name, _)| matches!(name.trim(), "r" | "rx" | "ry" | "d"))
        .flat_map(|(_, value)| numbers(value))
}

/// The numbers of an attribute or CSS text: the numeric prefix of every
/// word that starts like a number. Words are split at white space and CSS
/// or list punctuation, so `#1e9999` (a colour) and `a1e99` (a name) are
/// not numbers, while `9e35mm`, `-2.5e3` and `50%` are.
fn numbers(text: &str) -> impl Iterator<Item = f64> + '_ {
    text.split(|c: char| c.is_whitespace() || ",;:(){}'\"".contains(c))
        .filter_map(|w| {
            let b = w.as_bytes();
            let digits = |mut i: usize| {
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
                i
            };
            let mut i = usize::from(b.first().is_some_and(|&c| c == b'+' || c == b'-'));
            let int_end = digits(i);
            let mut end = int_end;
            if end < b.len() && b[end] == b'.' {
                end = digits(end + 1);
            }
            // a number needs a digit before or after the point
            if end == i || (end == i + 1 && b[i] == b'.') {
                return None;
            }
            i = end;
            if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                let s = i + 1 + usize::from(b.get(i + 1).is_some_and(|&c| c == b'+' || c == b'-'));
                let e = digits(s);
                if e > s {
                    end = e;
                }
            }
            w[..end].parse::<f64>().ok()
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc_check(svg: &str) -> Result<(), String> {
        let doc = roxmltree::Document::parse(svg).unwrap();
        check(&doc)
    }

    #[test]
    fn numbers_are_read_from_words_that_start_like_numbers() {
        let got: Vec<f64> = numbers("9e35mm, -2.5e3 50% .5 #1e9999 a1e99 rgb(1,2) 1e x").collect();
        assert_eq!(got, vec![9e35, -2.5e3, 50.0, 0.5, 1.0, 2.0, 1.0]);
    }

    #[test]
    fn huge_arcs_are_refused_and_ordinary_ones_pass() {
        let ok = r##"<svg xmlns="http://www.w3.org/2000/svg" width="256" height="256" viewBox="0 0 256 256">
            <style>circle { fill: #1e9999 }</style>
            <circle r="1e8" cx="5" cy="5"/><rect width="1e12" height="3" rx="4"/>
            <path d="M0 0 A 100 50 0 0 1 10 10 L 1e30 5" style="fill:red"/></svg>"##;
        assert_eq!(doc_check(ok), Ok(()));
        // other properties and namespaces are not arcs
        let other = r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:s="urn:x">
            <style>a:hover { stroke-width: 1e12 }</style>
            <circle r="3" s:rx="1e20" style="stroke-dasharray: 1e15"/></svg>"#;
        assert_eq!(doc_check(other), Ok(()));
        for (bad, what) in [
            (r#"<circle r="9e35"/>"#, "<circle> r"),
            (r#"<ellipse rx="3" ry="-2e10"/>"#, "<ellipse> ry"),
            (r#"<rect width="3" height="3" rx="1e300"/>"#, "<rect> rx"),
            (r#"<path d="M0 0 a 1e20 1 0 0 1 5 5"/>"#, "<path> d"),
            (r#"<circle style="r: 9e35"/>"#, "<circle> style"),
            (r#"<style>circle { r: 1e40px }</style>"#, "<style> CSS"),
            (r#"<svg width="1e20" height="1"/>"#, "<svg> width"),
        ] {
            let svg = format!(r#"<svg xmlns="http://www.w3.org/2000/svg">{bad}</svg>"#);
            let e = doc_check(&svg).unwrap_err();
            assert!(e.starts_with(what), "{bad}: {e}");
        }
    }
}
