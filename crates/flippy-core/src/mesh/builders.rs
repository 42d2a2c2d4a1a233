//! Mesh builders: the geodesic icosphere with the C++ flippy's `n_triang`
//! convention, the fixed-frame planar patch and the periodic planar patch.

use super::{rings_from_triangles, Boundary, Mesh, MeshError, Vec3};

/// Radius at which the shortest bond of `icosphere(n_triang, R)` equals `l_min`
/// (the C++ flippy's formula: the bonds along the original icosahedron edges
/// are the shortest ones and each spans 1/(n+1) of the edge's arc).
pub fn icosphere_radius_for_bond(n_triang: usize, l_min: f64) -> f64 {
    let half_edge_angle = (1.0 / (2.0 * (2.0 * std::f64::consts::PI / 5.0).sin())).asin();
    l_min / (2.0 * (half_edge_angle / (n_triang as f64 + 1.0)).sin())
}

/// Spherical linear interpolation between unit vectors: points equally spaced
/// in angle along the great circle, which is what makes the initial bonds
/// nearly uniform (flat subdivision then projection shortens edge bonds).
fn slerp(a: &Vec3, b: &Vec3, t: f64) -> Vec3 {
    let cos = a.dot(b).clamp(-1.0, 1.0);
    let omega = cos.acos();
    if omega < 1e-15 {
        return *a;
    }
    let s = omega.sin();
    a * (((1.0 - t) * omega).sin() / s) + b * ((t * omega).sin() / s)
}

/// Geodesic icosphere of radius `r`: every icosahedron edge is cut into
/// `n_triang + 1` arcs, giving 10 (n_triang+1)² + 2 nodes (n_triang = 7 → 642).
/// Nodes are spaced equally in angle along great circles; rings are ordered
/// counter-clockwise seen from outside.
pub fn icosphere(n_triang: usize, r: f64) -> Result<Mesh, MeshError> {
    if !(r.is_finite() && r > 0.0) {
        return Err(MeshError::global(format!(
            "icosphere radius must be a positive finite number, got {r}"
        )));
    }
    const MAX_N_TRIANG: usize = 200;
    if n_triang > MAX_N_TRIANG {
        // An icosphere of level n has 10 (n + 1)² + 2 nodes.
        let most = 10 * (MAX_N_TRIANG + 1).pow(2) + 2;
        return Err(MeshError::global(format!(
            "n_triang = {n_triang} is too large (at most {MAX_N_TRIANG}, i.e. {} nodes)",
            thousands(most)
        )));
    }
    let m = n_triang + 1;
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let raw = [
        [-1.0, phi, 0.0],
        [1.0, phi, 0.0],
        [-1.0, -phi, 0.0],
        [1.0, -phi, 0.0],
        [0.0, -1.0, phi],
        [0.0, 1.0, phi],
        [0.0, -1.0, -phi],
        [0.0, 1.0, -phi],
        [phi, 0.0, -1.0],
        [phi, 0.0, 1.0],
        [-phi, 0.0, -1.0],
        [-phi, 0.0, 1.0],
    ];
    let verts: Vec<Vec3> = raw
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]).normalize())
        .collect();
    // The 20 faces are the vertex triples whose pairwise distances equal the edge length.
    let edge_len = (verts[0] - verts[1]).norm();
    let is_edge = |a: usize, b: usize| ((verts[a] - verts[b]).norm() - edge_len).abs() < 1e-9;
    let mut faces = Vec::new();
    for a in 0..12 {
        for b in a + 1..12 {
            for c in b + 1..12 {
                if is_edge(a, b) && is_edge(b, c) && is_edge(a, c) {
                    let n = (verts[b] - verts[a]).cross(&(verts[c] - verts[a]));
                    if n.dot(&verts[a]) > 0.0 {
                        faces.push([a, b, c]);
                    } else {
                        faces.push([a, c, b]);
                    }
                }
            }
        }
    }
    debug_assert_eq!(faces.len(), 20);
    let mut edge_list = Vec::new();
    for a in 0..12 {
        for b in a + 1..12 {
            if is_edge(a, b) {
                edge_list.push((a, b));
            }
        }
    }
    let mut pos: Vec<Vec3> = verts.clone();
    // Interior nodes of each icosahedron edge, listed from lower to higher vertex id.
    let mut edge_nodes = std::collections::HashMap::new();
    for &(a, b) in &edge_list {
        let mut ids = Vec::with_capacity(m.saturating_sub(1));
        for t in 1..m {
            ids.push(pos.len() as u32);
            pos.push(slerp(&verts[a], &verts[b], t as f64 / m as f64));
        }
        edge_nodes.insert((a, b), ids);
    }
    let edge_node = |a: usize, b: usize, t: usize| -> u32 {
        // node number t (1..m-1) counted from a towards b
        if a < b {
            edge_nodes[&(a, b)][t - 1]
        } else {
            edge_nodes[&(b, a)][m - t - 1]
        }
    };
    let mut tris: Vec<[u32; 3]> = Vec::new();
    for &[a, b, c] in &faces {
        // Local grid P(row, s), row 0..=m from vertex a, s 0..=row from the ab side to the ac side.
        let mut grid: Vec<Vec<u32>> = Vec::with_capacity(m + 1);
        for row in 0..=m {
            let mut ids = Vec::with_capacity(row + 1);
            for s in 0..=row {
                let id = if row == 0 {
                    a as u32
                } else if row == m && s == 0 {
                    b as u32
                } else if row == m && s == m {
                    c as u32
                } else if s == 0 {
                    edge_node(a, b, row)
                } else if s == row {
                    edge_node(a, c, row)
                } else if row == m {
                    edge_node(b, c, s)
                } else {
                    let e1 = slerp(&verts[a], &verts[b], row as f64 / m as f64);
                    let e2 = slerp(&verts[a], &verts[c], row as f64 / m as f64);
                    pos.push(slerp(&e1, &e2, s as f64 / row as f64));
                    (pos.len() - 1) as u32
                };
                ids.push(id);
            }
            grid.push(ids);
        }
        for row in 0..m {
            for s in 0..=row {
                tris.push([grid[row][s], grid[row + 1][s], grid[row + 1][s + 1]]);
                if s < row {
                    tris.push([grid[row][s], grid[row + 1][s + 1], grid[row][s + 1]]);
                }
            }
        }
    }
    for p in &mut pos {
        *p *= r;
    }
    let (rings, frame) = rings_from_triangles(pos.len(), &tris)?;
    Mesh::from_rings(pos, rings, frame, Boundary::Closed)
}

/// Triangles of an `nx × ny` triangular lattice (rows offset by half a
/// spacing), oriented counter-clockwise seen from +z. With `wrap`, indices wrap
/// around in both directions (periodic patch; `ny` must be even).
fn lattice_triangles(nx: usize, ny: usize, wrap: bool) -> Vec<[u32; 3]> {
    let id = |ix: usize, iy: usize| (iy % ny * nx + ix % nx) as u32;
    let mut tris = Vec::new();
    let rows = if wrap { ny } else { ny - 1 };
    let cols = if wrap { nx } else { nx - 1 };
    for iy in 0..rows {
        for ix in 0..cols {
            if iy % 2 == 0 {
                tris.push([id(ix, iy), id(ix + 1, iy), id(ix, iy + 1)]);
                tris.push([id(ix + 1, iy), id(ix + 1, iy + 1), id(ix, iy + 1)]);
            } else {
                tris.push([id(ix, iy), id(ix + 1, iy), id(ix + 1, iy + 1)]);
                tris.push([id(ix, iy), id(ix + 1, iy + 1), id(ix, iy + 1)]);
            }
        }
    }
    tris
}

/// Largest patch the builders make: 4 million nodes (about 2 GB with geometry),
/// ten times the largest icosphere. Beyond it a typo such as
/// `planar_patch(100000, 100000, 1.0)` would abort the process on a failed
/// allocation (or overflow `nx * ny`) instead of getting an error.
const MAX_PATCH_NODES: usize = 4_000_000;

fn check_patch_size(what: &str, nx: usize, ny: usize) -> Result<(), MeshError> {
    match nx.checked_mul(ny) {
        Some(n) if n <= MAX_PATCH_NODES => Ok(()),
        _ => Err(MeshError::global(format!(
            "{what} of {nx} × {ny} nodes is too large (at most {MAX_PATCH_NODES} nodes)"
        ))),
    }
}

fn lattice_positions(nx: usize, ny: usize, spacing: f64) -> Vec<Vec3> {
    let h = spacing * 3f64.sqrt() / 2.0;
    let mut pos = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            let offset = if iy % 2 == 1 { 0.5 } else { 0.0 };
            pos.push(Vec3::new(
                spacing * (ix as f64 + offset),
                h * iy as f64,
                0.0,
            ));
        }
    }
    pos
}

/// Flat planar patch of `nx × ny` nodes on a triangular lattice with bond
/// length `spacing` in the z = 0 plane; its rim nodes form a fixed frame.
pub fn planar_patch(nx: usize, ny: usize, spacing: f64) -> Result<Mesh, MeshError> {
    if nx < 3 || ny < 3 {
        return Err(MeshError::global(format!(
            "planar patch needs at least 3 × 3 nodes, got {nx} × {ny}"
        )));
    }
    check_patch_size("planar patch", nx, ny)?;
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(MeshError::global(format!(
            "planar patch spacing must be positive and finite, got {spacing}"
        )));
    }
    let pos = lattice_positions(nx, ny, spacing);
    let tris = lattice_triangles(nx, ny, false);
    let (rings, frame) = rings_from_triangles(pos.len(), &tris)?;
    Mesh::from_rings(pos, rings, frame, Boundary::Frame)
}

/// Periodic planar patch of `nx × ny` nodes (ny even) on a triangular lattice
/// with bond length `spacing`; the box is `nx·spacing × ny·spacing·√3/2`.
pub fn periodic_patch(nx: usize, ny: usize, spacing: f64) -> Result<Mesh, MeshError> {
    if nx < 4 || ny < 4 || !ny.is_multiple_of(2) {
        return Err(MeshError::global(format!(
            "periodic patch needs nx ≥ 4 and an even ny ≥ 4, got {nx} × {ny}"
        )));
    }
    check_patch_size("periodic patch", nx, ny)?;
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(MeshError::global(format!(
            "periodic patch spacing must be positive and finite, got {spacing}"
        )));
    }
    let pos = lattice_positions(nx, ny, spacing);
    let tris = lattice_triangles(nx, ny, true);
    let (rings, frame) = rings_from_triangles(pos.len(), &tris)?;
    let lx = nx as f64 * spacing;
    let ly = ny as f64 * spacing * 3f64.sqrt() / 2.0;
    Mesh::from_rings(pos, rings, frame, Boundary::Periodic { lx, ly })
}

/// `n` with a comma between each group of three digits (404,012).
fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (k, c) in digits.chars().enumerate() {
        if k > 0 && (digits.len() - k).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}
