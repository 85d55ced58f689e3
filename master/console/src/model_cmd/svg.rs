//! An SVG drawing of a model's mean torso with its landmarks: three orthographic views
//! (from above, from the patient's right, from the patient's left), flat-shaded triangles
//! drawn back to front, targets as coloured dots with their names.

use std::fmt::Write;

use nalgebra::{Point3, Vector3};
use teleecho_master_core::shape::{Protocol, TorsoModel};

/// Pixels per metre.
const SCALE: f64 = 900.0;
/// Margin around each view, pixels.
const PAD: f64 = 30.0;

/// One view: the image's right and up directions in the model frame, and its title.
struct View {
    title: &'static str,
    right: Vector3<f64>,
    up: Vector3<f64>,
}

impl View {
    /// Towards the viewer.
    fn toward_viewer(&self) -> Vector3<f64> {
        self.right.cross(&self.up)
    }
}

fn colour(protocol: Protocol) -> &'static str {
    match protocol {
        Protocol::Fast => "#d62728",
        Protocol::Lung => "#1f77b4",
        Protocol::Cardiac => "#2ca02c",
    }
}

/// The SVG text (see the module documentation).
pub fn render(file: &TorsoModel) -> anyhow::Result<String> {
    let m = &file.model;
    let views = [
        View {
            title: "from above (patient's left to the right)",
            right: Vector3::x(),
            up: Vector3::y(),
        },
        View {
            title: "from the patient's right",
            right: -Vector3::y(),
            up: Vector3::z(),
        },
        View {
            title: "from the patient's left",
            right: Vector3::y(),
            up: Vector3::z(),
        },
    ];
    let targets: Vec<(String, Protocol, Point3<f64>)> = file
        .landmarks
        .iter()
        .map(|l| {
            l.position_on_model(&file.original_index, &m.mean_m)
                .map(|p| (l.name.clone(), l.protocol, p))
        })
        .collect::<Result<_, _>>()?;
    let light = Vector3::new(0.3, 0.4, 1.0).normalize();
    let mut body = String::new();
    let mut x_offset = 0.0;
    let mut height: f64 = 0.0;
    for view in &views {
        let toward = view.toward_viewer();
        let project = |p: &Point3<f64>| (p.coords.dot(&view.right), p.coords.dot(&view.up));
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for p in &m.mean_m {
            let (u, v) = project(p);
            lo = (lo.0.min(u), lo.1.min(v));
            hi = (hi.0.max(u), hi.1.max(v));
        }
        let w = (hi.0 - lo.0) * SCALE + 2.0 * PAD;
        let h = (hi.1 - lo.1) * SCALE + 2.0 * PAD + 20.0;
        height = height.max(h);
        let px = |p: &Point3<f64>| {
            let (u, v) = project(p);
            (
                x_offset + PAD + (u - lo.0) * SCALE,
                20.0 + PAD + (hi.1 - v) * SCALE,
            )
        };
        let _ = writeln!(
            body,
            r#"<text x="{:.0}" y="16" font-size="13">{}</text>"#,
            x_offset + PAD,
            view.title
        );
        // Faces towards the viewer, far ones first.
        let mut faces: Vec<(f64, [usize; 3], f64)> = m
            .triangles
            .iter()
            .filter_map(|t| {
                let [a, b, c] = t.map(|i| m.mean_m[i as usize]);
                let n = (b - a).cross(&(c - a)).try_normalize(1e-15)?;
                if n.dot(&toward) <= 0.0 {
                    return None;
                }
                let depth = (a.coords + b.coords + c.coords).dot(&toward) / 3.0;
                let shade = 0.25 + 0.7 * n.dot(&light).abs();
                Some((depth, t.map(|i| i as usize), shade))
            })
            .collect();
        faces.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, t, shade) in faces {
            let g = (shade.clamp(0.0, 1.0) * 235.0) as u8;
            let pts: Vec<String> = t
                .iter()
                .map(|&i| {
                    let (x, y) = px(&m.mean_m[i]);
                    format!("{x:.0},{y:.0}")
                })
                .collect();
            let _ = writeln!(
                body,
                r#"<polygon points="{}" fill="rgb({g},{g},{})"/>"#,
                pts.join(" "),
                g.saturating_add(8)
            );
        }
        // Only targets on the half facing the viewer.
        let centre = m.mean_m.iter().map(|q| q.coords.dot(&toward)).sum::<f64>()
            / m.n_points().max(1) as f64;
        for (name, protocol, p) in &targets {
            if p.coords.dot(&toward) < centre {
                continue;
            }
            let (x, y) = px(p);
            let _ = writeln!(
                body,
                r#"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="{}" stroke="white"/><text x="{:.1}" y="{:.1}" font-size="10">{name}</text>"#,
                colour(*protocol),
                x + 7.0,
                y + 3.0
            );
        }
        x_offset += w;
    }
    let legend_y = height + 14.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" font-family="sans-serif">"#,
        x_offset,
        legend_y + 10.0
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    svg.push_str(&body);
    let _ = writeln!(
        svg,
        r#"<text x="{PAD}" y="{legend_y:.0}" font-size="12"><tspan fill="{}">● FAST</tspan>  <tspan fill="{}">● lung (BLUE)</tspan>  <tspan fill="{}">● cardiac</tspan>  mean of {} training shapes, {} points</text>"#,
        colour(Protocol::Fast),
        colour(Protocol::Lung),
        colour(Protocol::Cardiac),
        file.provenance.shapes,
        m.n_points()
    );
    svg.push_str("</svg>\n");
    Ok(svg)
}
