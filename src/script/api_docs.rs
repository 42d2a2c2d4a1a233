//! One-line descriptions of every registered script function, used by the
//! REPL's `:help`, tab completion and `flippy api` (the API reference). A test
//! checks that every function the engine exposes is listed here.

/// (name, signature, description) for each script function and property.
pub const API: &[(&str, &str, &str)] = &[
    // meshes
    ("icosphere", "icosphere(n_triang, R) -> Mesh", "geodesic icosphere, 10(n+1)²+2 nodes (n = 7 → 642)"),
    ("icosphere_radius", "icosphere_radius(n_triang, l_min) -> float", "radius at which the shortest bond is l_min"),
    ("planar_patch", "planar_patch(nx, ny, spacing) -> Mesh", "flat triangular-lattice patch with a fixed rim"),
    ("periodic_patch", "periodic_patch(nx, ny, spacing) -> Mesh", "periodic flat patch (ny even)"),
    ("nodes", "mesh.nodes", "number of nodes"),
    ("edges", "mesh.edges", "number of bonds"),
    ("triangles", "mesh.triangles", "number of triangles"),
    ("area", "mesh.area / node.area", "total area / node's mixed-Voronoi area"),
    ("volume", "mesh.volume / node.volume", "enclosed volume / node's share"),
    ("unit_bending_energy", "mesh.unit_bending_energy / node.unit_bending_energy", "Σ ½A|K|² (8π for a sphere) / node term"),
    ("helfrich_sum", "mesh.helfrich_sum", "Σ ½A|K − c0 n̂|² (the bending energy per unit κ)"),
    ("reduced_volume", "mesh.reduced_volume", "v = 6√π V / A^{3/2}"),
    ("boundary", "mesh.boundary", "\"closed\", \"frame\" or \"periodic\""),
    ("node", "mesh.node(i) -> Node", "snapshot of node i"),
    ("bending_energy", "mesh.bending_energy(\"julicher\")", "bending energy per unit κ in a scheme (with c0)"),
    ("bond_range", "mesh.bond_range() -> [min, max]", "shortest and longest bond"),
    ("validate", "mesh.validate()", "check manifold, orientation, Euler characteristic (error names the node)"),
    ("euler_characteristic", "mesh.euler_characteristic()", "V − E + F"),
    ("self_intersections", "mesh.self_intersections() -> int", "triangle pairs that meet other than at shared vertices/edges (whole-mesh test; closed and framed meshes)"),
    ("scale", "mesh.scale(sx, sy, sz) / mesh.scale(s)", "scale positions"),
    ("translate", "mesh.translate(dx, dy, dz)", "shift positions"),
    ("copy", "mesh.copy() -> Mesh", "independent copy"),
    ("recompute", "mesh.recompute()", "recompute all geometry from scratch"),
    ("positions", "mesh.positions() -> [[x,y,z], ...]", "all node positions"),
    ("set_position", "mesh.set_position(i, [x, y, z])", "move a node (outside any updater)"),
    ("set_c0", "mesh.set_c0(i, c0)", "spontaneous curvature of node i"),
    ("set_c0_all", "mesh.set_c0_all(c0)", "same c0 on every node"),
    ("set_c0_where", "mesh.set_c0_where(|node| cond, c0) -> count", "c0 on the nodes where the predicate holds"),
    ("set_c0_fn", "mesh.set_c0_fn(|node| c0)", "c0 from a function of the node"),
    ("nodes_where", "mesh.nodes_where(|node| cond) -> [ids]", "ids of the nodes where the predicate holds"),
    ("id", "node.id", "node id"),
    ("pos", "node.pos", "position [x, y, z]"),
    ("x", "node.x", "x coordinate"),
    ("y", "node.y", "y coordinate"),
    ("z", "node.z", "z coordinate"),
    ("curvature", "node.curvature", "curvature vector K (outward on a sphere)"),
    ("normal", "node.normal", "outward unit normal"),
    ("mean_curvature", "node.mean_curvature", "signed H = K·n̂/2 (+1/R on a sphere)"),
    ("energy", "node.energy / mc.energy", "node's ½A|K − c0 n̂|² / total energy of the updater's scene"),
    ("c0", "node.c0", "spontaneous curvature"),
    ("valence", "node.valence", "number of neighbours"),
    ("frame", "node.frame", "whether it is a fixed rim node"),
    ("neighbours", "node.neighbours", "neighbour ids in ring order"),
    // energies
    ("helfrich", "helfrich(#{kappa, scheme})", "κ Σ ½A|K − c0 n̂|² (Helfrich bending with per-node c0); scheme \"meyer\" (default), \"barycentric\", \"julicher\", \"kantor_nelson\""),
    ("area_constraint", "area_constraint(#{k, target})", "k (A − target)² / target"),
    ("volume_constraint", "volume_constraint(#{k, target})", "k (V − target)² / target"),
    ("tension", "tension(#{sigma})", "σ A"),
    ("pressure", "pressure(#{dp})", "−Δp V"),
    ("gravity", "gravity(#{g})", "g Σ z_i"),
    ("wall", "wall(#{z, k})", "flat wall at z (hard if k = 0, else k/2 (z − z_i)² below it)"),
    ("trap", "trap(mesh, #{nodes, k, anchor})", "k/2 |x_i − anchor|² on the nodes (anchor: their start positions if absent)"),
    ("force", "force(mesh, #{nodes, f})", "constant force f on the nodes (−f·x_i)"),
    ("custom_energy", "custom_energy(Fn(\"name\"), params)", "script energy f(node, mesh, params), C++ flippy form: ΔE = f after − f before"),
    ("node_energy", "node_energy(Fn(\"name\"), params)", "per-node script energy, summed over the nodes an update touches"),
    ("elastic_region", "elastic_region(mesh, #{k, nodes})", "non-fluid region: bonds between the nodes never flip and carry springs k/2 (l − l0)², l0 = length now"),
    ("line_tension", "line_tension(mesh, #{tau, nodes})", "domain of the nodes with boundary energy τ L (L: dual contour through mixed triangles); keeps a domain together"),
    ("particle", "particle(#{center, radius, w, shell, step, axes})", "sphere: nodes stay ≥ radius from center, −w per unit area within shell; step > 0 moves it by MC (axes \"xyz\" or \"z\")"),
    ("+", "energy + energy", "compose energy terms"),
    // updater
    ("metropolis", "metropolis(mesh, energy, #{l_min, l_max, kT, step, seed, flip_mode, bond_rule, move_shape, min_valence, max_valence, hard_core, strict_self_avoidance})", "Metropolis updater; strict_self_avoidance: true rejects any update after which two triangles would meet (exact self-avoidance, slower)"),
    ("move_sweep", "mc.move_sweep()", "one move attempt per mobile node, shuffled order"),
    ("flip_sweep", "mc.flip_sweep()", "as many flip attempts as edges (counts one sweep)"),
    ("sweep", "mc.sweep() / mc.sweep(n)", "move sweep + flip sweep, n times"),
    ("move_node", "mc.move_node(i) -> bool", "one move attempt of node i"),
    ("flip_node", "mc.flip_node(i) -> bool", "flip a random bond of node i (C++ flippy style)"),
    ("flip_edge", "mc.flip_edge(i, j) -> bool", "attempt to flip bond i–j"),
    ("run", "mc.run(total, every, |mc| ...)", "sweep until total sweeps, trace row + callback every `every` (resumable)"),
    ("record", "mc.record()", "append a trace row now"),
    ("trap_force", "mc.trap_force() -> [fx, fy, fz]", "total force of the harmonic traps on the membrane, Σ k (anchor − x)"),
    ("shift_traps", "mc.shift_traps([dx, dy, dz])", "move every trap anchor (pull a tether step by step)"),
    ("sweeps", "mc.sweeps", "completed sweeps"),
    ("mesh", "mc.mesh", "the updater's mesh"),
    ("seed", "mc.seed", "RNG seed"),
    ("l_min", "mc.l_min", "minimum bond length"),
    ("l_max", "mc.l_max", "maximum bond length"),
    ("flip_mode", "mc.flip_mode", "\"edge\", \"neighbour\" or \"cpp\""),
    ("lowered", "mc.lowered", "whether the script energy was compiled to native code"),
    ("kT", "mc.kT (get/set)", "temperature"),
    ("particles", "mc.particles -> [#{center, radius, w, shell, effective_radius, adhered_area, wrapped_fraction}]", "the scene's particles now"),
    ("wrapped_fraction", "mc.wrapped_fraction(k) -> float", "particle k's adhered area / 4π(radius + shell/2)²"),
    ("adhered_area", "mc.adhered_area(k) -> float", "membrane area in particle k's contact shell"),
    ("spring_energy", "mc.spring_energy", "Σ k/2 (l − l0)² of the elastic region"),
    ("line_energy", "mc.line_energy", "τ L of the line_tension domain (0 without one)"),
    ("line_length", "mc.line_length", "boundary length L of the line_tension domain"),
    ("adhesion_energy", "mc.adhesion_energy", "−Σ w A_i over nodes in particle shells"),
    ("step", "mc.step (get/set)", "move step δ"),
    ("move_acceptance", "mc.move_acceptance", "accepted fraction of moves"),
    ("flip_acceptance", "mc.flip_acceptance", "accepted fraction of flips"),
    ("stats", "mc.stats", "counts per update kind and rejection cause"),
    ("reset_stats", "mc.reset_stats()", "zero the statistics"),
    ("trace", "mc.trace", "recorded trace rows (array of maps)"),
    ("checkpoint", "checkpoint(mc, path)", "write a checkpoint atomically"),
    ("resume", "resume(mesh, energy, path) -> Updater", "continue from a checkpoint (bit-identical)"),
    // files
    ("save_egg", "save_egg(mesh, path)", "C++ flippy egg JSON"),
    ("load_egg", "load_egg(path) -> Mesh", "read an egg (geometry recomputed)"),
    ("save_vtk", "save_vtk(mesh, path)", "VTK polydata with curvature, area, energy, c0"),
    ("save_ply", "save_ply(mesh, path)", "PLY mesh"),
    ("save_obj", "save_obj(mesh, path)", "OBJ mesh"),
    ("load_ply", "load_ply(path) -> Mesh", "read a PLY mesh"),
    ("load_obj", "load_obj(path) -> Mesh", "read an OBJ mesh"),
    ("render_png", "render_png(mesh, path [, #{view, title, color, particles: mc, values}])", "shaded picture coloured by mean curvature or by `values` (one number per node), with mc's particles as grey spheres"),
    ("cross_section", "cross_section(mesh, path, #{normal, offset, title})", "SVG/PNG slice through the mesh"),
    ("save_trace", "save_trace(mc, path)", "CSV trace"),
    ("save_csv", "save_csv(path, [names], [[row], ...])", "CSV table of numbers (one row per inner array)"),
    ("plot_trace", "plot_trace(mc, path [, title])", "SVG/PNG plot of the trace"),
    ("plot_series", "plot_series(path, #{x: [...], series: #{name: [...]}, x_label, title})", "SVG/PNG plot of any series, one panel each"),
    ("out_dir", "out_dir()", "the output directory"),
    // analysis
    ("mean", "mean(array)", "arithmetic mean"),
    ("autocorrelation_time", "autocorrelation_time(array)", "integrated autocorrelation time τ (Sokal window; 0.5 = uncorrelated)"),
    ("block_average", "block_average(array) -> #{mean, std_error, n_blocks, block_size, converged}", "mean with its standard error (Flyvbjerg–Petersen blocking)"),
    ("equilibration_index", "equilibration_index(array)", "first index to keep (maximises the effective sample count)"),
    ("trace_column", "mc.trace_column(name) -> array", "one column of the trace (energy, reduced_volume, ...)"),
    ("principal_axes", "mesh.principal_axes() -> #{centroid, moments, axes, asphericity}", "area-weighted gyration tensor"),
    ("vesicle_modes", "vesicle_modes(mesh, l_max) -> [⟨|u_lm|²⟩_m for l = 0..l_max]", "spherical-harmonic amplitudes of r(θ, φ), area-weighted, m-averaged"),
    ("milner_safran_fit", "milner_safran_fit(means, kT, l_lo, l_hi) -> #{kappa, sigma_bar, model}", "fit ⟨|u_lm|²⟩ = kT / (κ (l−1)(l+2)(l(l+1) + σ̄))"),
    ("spheroid_bending_energy", "spheroid_bending_energy(a, c)", "exact ½∮(2H)²dA of the spheroid x = y = a, z = c"),
    ("axisymmetric_reference", "axisymmetric_reference(v, \"oblate\"|\"prolate\"|\"stomatocyte\")", "minimum-energy axisymmetric vesicle at reduced volume v: #{reduced_energy, contour, ...}"),
    // checks and math
    ("assert", "assert(cond [, msg])", "fail the script unless cond"),
    ("assert_near", "assert_near(a, b, tol [, msg])", "fail unless |a − b| ≤ tol"),
    ("dot", "dot(a, b)", "dot product of 3-vectors"),
    ("cross", "cross(a, b)", "cross product"),
    ("norm", "norm(a)", "length of a 3-vector"),
    ("sqr", "sqr(x)", "x²"),
];

/// Names, for completion.
pub fn names() -> Vec<&'static str> {
    let mut v: Vec<&str> = API.iter().map(|a| a.0).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The reference as markdown.
pub fn markdown() -> String {
    let mut s = String::from("| call | what it does |\n| --- | --- |\n");
    for (_, sig, doc) in API {
        s.push_str(&format!("| `{}` | {} |\n", sig.replace('|', "\\|"), doc));
    }
    s
}
