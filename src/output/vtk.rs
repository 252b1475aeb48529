//! Particle frames as legacy VTK PolyData (vertices), which ParaView opens directly; written
//! with the `vtkio` crate (a maintained reader/writer of the format) rather than by hand.

use crate::sph::world::World;
use std::path::Path;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, PolyDataPiece, Version, VertexNumbers, Vtk,
};

/// Writes the fluid particles of `world` (positions, velocity, pressure, density, apparent
/// viscosity, shear rate, path length, id and every rheology state slot) to `path`, particles
/// in id order so frames of one run can be compared.
pub fn write_frame(world: &World, path: &Path) -> std::io::Result<()> {
    let f = &world.fluid;
    let n = f.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| f.id[i]);
    let pts: Vec<f64> = order.iter().flat_map(|&i| f.x[i].0).collect();
    let vel: Vec<f64> = order.iter().flat_map(|&i| f.v[i].0).collect();
    let scal = |name: &str, v: Vec<f64>| Attribute::scalars(name, 1).with_data(v);
    let mut point = vec![
        Attribute::vectors("velocity_m_s").with_data(vel),
        scal("pressure_pa", order.iter().map(|&i| f.p[i]).collect()),
        scal("density_kg_m3", order.iter().map(|&i| f.rho[i]).collect()),
        scal("viscosity_pa_s", order.iter().map(|&i| f.mu[i]).collect()),
        scal(
            "shear_rate_1_s",
            order.iter().map(|&i| f.shear_rate[i]).collect(),
        ),
        scal("path_length_m", order.iter().map(|&i| f.path[i]).collect()),
        scal("id", order.iter().map(|&i| f.id[i] as f64).collect()),
    ];
    let names = world.rheology().state_names();
    for (k, name) in names.iter().enumerate() {
        point.push(scal(name, order.iter().map(|&i| f.state[i][k]).collect()));
    }
    let mut verts = Vec::with_capacity(2 * n);
    for i in 0..n as u32 {
        verts.push(1);
        verts.push(i);
    }
    let vtk = Vtk {
        version: Version::new((4, 2)),
        title: format!("calib fluid particles t={} s", world.time()),
        byte_order: ByteOrder::BigEndian,
        file_path: None,
        data: DataSet::inline(PolyDataPiece {
            points: pts.into(),
            verts: Some(VertexNumbers::Legacy {
                num_cells: n as u32,
                vertices: verts,
            }),
            lines: None,
            polys: None,
            strips: None,
            data: Attributes {
                point,
                cell: vec![],
            },
        }),
    };
    let mut buf = Vec::new();
    vtk.write_legacy(&mut buf)
        .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
    super::write_atomic(path, &buf)
}
