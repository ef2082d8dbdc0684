//! The HTML of a view: one file, opened from disk with no server and no
//! network — the template, the vendored three.js bundle (a classic script
//! defining `THREE`: a page from disk cannot import ES modules from files
//! beside it), the viewer script and the view's data as JSON, each inlined.

use crate::scene::View;

/// The page's template (`{{TITLE}}`, `{{DATA}}`, `{{THREE}}`, `{{VIEWER}}`).
const TEMPLATE: &str = include_str!("../assets/viewer.html");
/// three.js 0.188.0 with OrbitControls and ConvexGeometry (`assets/three/build.sh`).
pub const THREE: &str = include_str!("../assets/three/three.min.js");
/// The viewer: draws a view's data (`assets/viewer.js`).
pub const VIEWER: &str = include_str!("../assets/viewer.js");

/// The largest page the bundled hand's five-grasp simulation with its
/// trajectories may give (tested).
pub const MAX_PAGE_BYTES: usize = 5_000_000;

/// The page of a view.
pub fn html(view: &View, title: &str) -> String {
    let data = serde_json::to_string(view).expect("a view serialises");
    // Inside a <script> element nothing may read as a tag: every `<` of
    // the data (in strings only) is written as its JSON escape.
    let data = data.replace('<', "\\u003c");
    TEMPLATE
        .replacen("{{TITLE}}", &escape(title), 1)
        .replacen("{{DATA}}", &data, 1)
        .replacen("{{THREE}}", THREE, 1)
        .replacen("{{VIEWER}}", VIEWER, 1)
}

/// Text as HTML text.
fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inlined_scripts_cannot_end_their_script_element() {
        for (name, s) in [("three", THREE), ("viewer", VIEWER)] {
            assert!(!s.to_ascii_lowercase().contains("</script"), "{name}");
        }
        assert!(THREE.starts_with("/* three.js 0.188.0"));
    }

    #[test]
    fn the_template_has_each_slot_once() {
        for slot in ["{{TITLE}}", "{{DATA}}", "{{THREE}}", "{{VIEWER}}"] {
            assert_eq!(TEMPLATE.matches(slot).count(), 1, "{slot}");
        }
    }

    #[test]
    fn a_title_and_data_with_markup_stay_text() {
        let v = View {
            schema: crate::SCHEMA,
            hand: "</script><b>".into(),
            file: "x".into(),
            grasps: Vec::new(),
        };
        let page = html(&v, "a <b> & \"c\"");
        assert!(page.contains("<title>a &lt;b&gt; &amp; &quot;c&quot;</title>"));
        assert!(page.contains(r#""hand":"\u003c/script>\u003cb>""#));
        assert_eq!(page.matches("</script>").count(), 4);
    }
}
