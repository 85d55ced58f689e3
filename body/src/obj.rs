//! Wavefront OBJ input for body meshes: `v` and `f` lines only (everything else is
//! skipped), polygons fan-triangulated, 1-based or negative (relative) indices, and the
//! `v`, `v/vt`, `v//vn` and `v/vt/vn` reference forms. Coordinates are taken as metres in
//! the bed frame, unchanged.

use std::path::{Path, PathBuf};

use nalgebra::Point3;
use thiserror::Error;

use super::BodyMesh;

/// Why an OBJ file could not be read.
#[derive(Debug, Error)]
pub enum ObjError {
    /// The file could not be read (missing, unreadable, not UTF-8).
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A line is malformed.
    #[error("line {line}: {problem}")]
    Line {
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        problem: ObjProblem,
    },
    /// The file has no faces (an empty file, or vertices only).
    #[error("no faces")]
    NoFaces,
}

/// What is wrong with an OBJ line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObjProblem {
    /// A token that should be a number is not one.
    #[error("`{0}` is not a number")]
    BadNumber(String),
    /// A `v` line with fewer than three coordinates.
    #[error("a vertex needs three coordinates")]
    MissingCoordinate,
    /// A coordinate is NaN or infinite.
    #[error("coordinate `{0}` is not finite")]
    NonFinite(String),
    /// Index 0 (OBJ indices start at 1).
    #[error("vertex index 0 (OBJ indices start at 1)")]
    IndexZero,
    /// An index names a vertex that does not exist.
    #[error("vertex index {index} is out of range ({count} vertices)")]
    IndexOutOfRange {
        /// The index as written.
        index: i64,
        /// Vertices available to it.
        count: usize,
    },
    /// A face with fewer than three vertices.
    #[error("a face needs at least three vertices, this one has {0}")]
    TooFewVertices(usize),
    /// More vertices than a `u32` index can name.
    #[error("too many vertices")]
    TooManyVertices,
}

/// Reads an OBJ file (see the module documentation).
pub fn load_obj(path: impl AsRef<Path>) -> Result<BodyMesh, ObjError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| ObjError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_obj(&text)
}

/// Parses OBJ text (see the module documentation).
pub fn parse_obj(text: &str) -> Result<BodyMesh, ObjError> {
    let mut vertices_m = Vec::new();
    // Face corners as 0-based indices, with the line they came from; positive indices may
    // refer to vertices defined further down, so ranges are checked at the end.
    let mut corners: Vec<(usize, i64, u32)> = Vec::new();
    let mut triangles = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let err = |problem| ObjError::Line { line, problem };
        let content = raw.split('#').next().unwrap_or("");
        let mut tokens = content.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    let t = tokens.next().ok_or(err(ObjProblem::MissingCoordinate))?;
                    let x: f64 = t
                        .parse()
                        .map_err(|_| err(ObjProblem::BadNumber(t.to_owned())))?;
                    if !x.is_finite() {
                        return Err(err(ObjProblem::NonFinite(t.to_owned())));
                    }
                    *c = x;
                }
                if vertices_m.len() >= u32::MAX as usize {
                    return Err(err(ObjProblem::TooManyVertices));
                }
                vertices_m.push(Point3::new(p[0], p[1], p[2]));
            }
            Some("f") => {
                let first = corners.len();
                for t in tokens {
                    let v = t.split('/').next().unwrap_or("");
                    let index: i64 = v
                        .parse()
                        .map_err(|_| err(ObjProblem::BadNumber(t.to_owned())))?;
                    let resolved = match index {
                        0 => return Err(err(ObjProblem::IndexZero)),
                        i if i > 0 => i - 1,
                        i => vertices_m.len() as i64 + i,
                    };
                    if resolved < 0 {
                        return Err(err(ObjProblem::IndexOutOfRange {
                            index,
                            count: vertices_m.len(),
                        }));
                    }
                    let resolved = u32::try_from(resolved).map_err(|_| {
                        err(ObjProblem::IndexOutOfRange {
                            index,
                            count: vertices_m.len(),
                        })
                    })?;
                    corners.push((line, index, resolved));
                }
                let n = corners.len() - first;
                if n < 3 {
                    return Err(err(ObjProblem::TooFewVertices(n)));
                }
                for j in 1..n - 1 {
                    triangles.push([first, first + j, first + j + 1]);
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return Err(ObjError::NoFaces);
    }
    let count = vertices_m.len();
    if let Some(&(line, index, _)) = corners.iter().find(|c| c.2 as usize >= count) {
        return Err(ObjError::Line {
            line,
            problem: ObjProblem::IndexOutOfRange { index, count },
        });
    }
    let triangles = triangles
        .into_iter()
        .map(|t| t.map(|c| corners[c].2))
        .collect();
    Ok(BodyMesh {
        vertices_m,
        triangles,
    })
}

#[cfg(test)]
mod tests {
    #![allow(
        clippy::unwrap_used,
        clippy::expect_used,
        reason = "tests fail by panicking"
    )]

    use super::super::{BodyParams, synthesize};
    use super::*;

    fn line_problem(text: &str) -> (usize, ObjProblem) {
        match parse_obj(text) {
            Err(ObjError::Line { line, problem }) => (line, problem),
            other => panic!("expected a line error, got {other:?}"),
        }
    }

    #[test]
    fn polygons_and_index_forms_are_read() {
        let text = "# a quad and a triangle\n\
                    o thing\n\
                    v 0 0 0\n\
                    v 1 0 0\n\
                    v 1 1 0.5\n\
                    v 0 1 0.5 1.0\n\
                    vt 0 0\n\
                    vn 0 0 1\n\
                    g body\n\
                    s off\n\
                    f 1/1/1 2/1/1 3//1 4\n\
                    f -4 -3 -1 # relative\n";
        let m = parse_obj(text).unwrap();
        assert_eq!(m.vertices_m.len(), 4);
        assert_eq!(m.vertices_m[3], Point3::new(0.0, 1.0, 0.5));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 3]]);
    }

    #[test]
    fn a_body_round_trips_through_a_file() {
        let body = synthesize(&BodyParams::default()).unwrap();
        let path = std::env::temp_dir().join(format!("teleecho-body-{}.obj", std::process::id()));
        body.write_obj(&path).unwrap();
        let back = load_obj(&path);
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back.unwrap(), body);
        let missing = load_obj(std::env::temp_dir().join("teleecho-no-such-file.obj"));
        assert!(matches!(missing, Err(ObjError::Io { .. })));
    }

    #[test]
    fn malformed_files_give_the_line() {
        let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
        assert_eq!(
            line_problem("v 0 0 0\nv 1 x 0\n"),
            (2, ObjProblem::BadNumber("x".into()))
        );
        assert_eq!(line_problem("v 0 0\n"), (1, ObjProblem::MissingCoordinate));
        assert_eq!(
            line_problem("v 0 NaN 0\n"),
            (1, ObjProblem::NonFinite("NaN".into()))
        );
        assert_eq!(
            line_problem("v 0 0 inf\n"),
            (1, ObjProblem::NonFinite("inf".into()))
        );
        assert_eq!(
            line_problem(&format!("{tri}f 0 1 2\n")),
            (4, ObjProblem::IndexZero)
        );
        assert_eq!(
            line_problem(&format!("{tri}f 1 2 4\n")),
            (4, ObjProblem::IndexOutOfRange { index: 4, count: 3 })
        );
        assert_eq!(
            line_problem(&format!("{tri}f 1 2 -4\n")),
            (
                4,
                ObjProblem::IndexOutOfRange {
                    index: -4,
                    count: 3
                }
            )
        );
        assert_eq!(
            line_problem(&format!("{tri}f 1 2\n")),
            (4, ObjProblem::TooFewVertices(2))
        );
        assert_eq!(
            line_problem(&format!("{tri}f 1 2 a/1\n")),
            (4, ObjProblem::BadNumber("a/1".into()))
        );
        assert_eq!(
            line_problem(&format!("{tri}f 1 2 99999999999999999999\n")),
            (4, ObjProblem::BadNumber("99999999999999999999".into()))
        );
        assert!(matches!(parse_obj(""), Err(ObjError::NoFaces)));
        assert!(matches!(parse_obj(tri), Err(ObjError::NoFaces)));
        // A forward reference is fine when the vertex turns up later.
        assert!(parse_obj("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n").is_ok());
    }
}
