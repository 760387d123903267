//! The Rapier world: ground and plants as colliders tagged with their material, and ray queries
//! through Rapier's query pipeline with leaf-gap see-through.
//!
//! A collider's `user_data` packs its [`Material`] (high 64 bits) and the index of its record in
//! the [`Garden`] (low 64 bits), so a hit maps straight back to colour and shape. The world is a
//! `PhysicsWorld`, so the robot of a later issue can be inserted as a rigid body beside the garden.

use crate::camera::Vec3;
use crate::garden::{Garden, Material};
use crate::noise::value3;
use rapier3d::prelude::*;

/// Leaf clusters are perforated: a hit whose gap noise says "gap" is passed through, at most this
/// many times per ray (then the ray stops at the next surface as if it were solid).
pub const MAX_GAP_SKIPS: usize = 4;

/// Spatial frequency of the leaf-gap noise (1/m): gaps of a few centimetres, like between leaves.
const GAP_FREQ: f32 = 45.0;

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// Material of the collider.
    pub material: Material,
    /// Index into `garden.blobs` (Leaf, Weed) or `garden.twigs` (Bark); 0 for Soil.
    pub index: usize,
}

/// The garden as a Rapier world.
pub struct World {
    /// The Rapier state; add bodies (the robot) here.
    pub physics: PhysicsWorld,
    /// The ground collider.
    pub ground: ColliderHandle,
    /// The garden this world was built from.
    pub garden: Garden,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("colliders", &self.physics.colliders.len())
            .field("garden_seed", &self.garden.seed)
            .finish()
    }
}

fn tag(material: Material, index: usize) -> u128 {
    ((material as u128) << 64) | index as u128
}

fn untag(data: u128) -> (Material, usize) {
    let m = match (data >> 64) as u8 {
        1 => Material::Leaf,
        2 => Material::Bark,
        3 => Material::Weed,
        _ => Material::Soil,
    };
    (m, (data & u64::MAX as u128) as usize)
}

/// Gap test for a point on a leaf cluster: pure function of the point, so shadows and views agree.
pub fn is_gap(p: Vec3, gap: f32, seed: u32) -> bool {
    value3(p.x * GAP_FREQ, p.y * GAP_FREQ, p.z * GAP_FREQ, seed) < gap
}

impl World {
    /// Builds colliders for every plant part, weed and the ground, and fills the query BVH.
    pub fn new(garden: Garden) -> World {
        let mut physics = PhysicsWorld::new();
        let t = &garden.terrain;
        let mut verts = Vec::with_capacity(t.nx * t.ny);
        for j in 0..t.ny {
            for i in 0..t.nx {
                let x = t.x0 + i as f32 * t.cell;
                let y = t.y0 + j as f32 * t.cell;
                verts.push(Vec3::new(
                    x,
                    y,
                    t.heights.get(j * t.nx + i).copied().unwrap_or(0.0),
                ));
            }
        }
        let mut tris = Vec::with_capacity((t.nx - 1) * (t.ny - 1) * 2);
        for j in 0..t.ny - 1 {
            for i in 0..t.nx - 1 {
                let v00 = (j * t.nx + i) as u32;
                let v10 = v00 + 1;
                let v01 = v00 + t.nx as u32;
                let v11 = v01 + 1;
                // Same split as Terrain::height: diagonal from (0,0) to (1,1).
                tris.push([v00, v10, v11]);
                tris.push([v00, v11, v01]);
            }
        }
        let ground_builder = match ColliderBuilder::trimesh(verts, tris) {
            Ok(b) => b,
            // The grid always has ≥ 2×2 vertices, so this cannot happen; fall back to a slab.
            Err(_) => {
                ColliderBuilder::cuboid(1.0e3, 1.0e3, 0.1).translation(Vec3::new(0.0, 0.0, -0.1))
            }
        };
        let ground =
            physics.insert_collider(ground_builder.user_data(tag(Material::Soil, 0)), None);
        for (i, b) in garden.blobs.iter().enumerate() {
            let m = if b.plant == usize::MAX {
                Material::Weed
            } else {
                Material::Leaf
            };
            physics.insert_collider(
                ColliderBuilder::ball(b.radius)
                    .translation(b.centre)
                    .user_data(tag(m, i)),
                None,
            );
        }
        for (i, tw) in garden.twigs.iter().enumerate() {
            physics.insert_collider(
                ColliderBuilder::capsule_from_endpoints(tw.a, tw.b, tw.radius)
                    .user_data(tag(Material::Bark, i)),
                None,
            );
        }
        // Queries see nothing until the broad phase has been filled.
        physics.detect_collisions(&(), &());
        World {
            physics,
            ground,
            garden,
        }
    }

    /// First plant/weed surface along the unit ray within `max_t`, passing through leaf gaps.
    /// The ground is not tested (the renderer intersects the terrain analytically; see
    /// [`World::cast`] for a query that includes it).
    pub fn trace_plants(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        let filter = QueryFilter::default().exclude_collider(self.ground);
        let qp = self.physics.query_pipeline_with_filter(filter);
        let seed = self.garden.texture_seed;
        let mut start = 0.0f32;
        for skip in 0..=MAX_GAP_SKIPS {
            let ray = Ray::new(origin + dir * start, dir);
            let (handle, toi) = qp.cast_ray(&ray, max_t - start, true)?;
            let data = self
                .physics
                .colliders
                .get(handle)
                .map_or(0, |c| c.user_data);
            let (material, index) = untag(data);
            let t = start + toi;
            if matches!(material, Material::Leaf | Material::Weed)
                && skip < MAX_GAP_SKIPS
                && let Some(b) = self.garden.blobs.get(index)
            {
                let p = origin + dir * t;
                {
                    if is_gap(p, b.gap, seed) {
                        // Continue from where the ray leaves this ball.
                        let oc = origin - b.centre;
                        let bq = oc.dot(dir);
                        let c = oc.dot(oc) - b.radius * b.radius;
                        let disc = (bq * bq - c).max(0.0);
                        let exit = -bq + disc.sqrt();
                        start = exit.max(t) + 1e-3;
                        if start >= max_t {
                            return None;
                        }
                        continue;
                    }
                }
            }
            return Some(Hit { t, material, index });
        }
        None
    }

    /// First surface of any kind (ground included, no leaf gaps) along a unit ray.
    pub fn cast(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        let qp = self.physics.query_pipeline();
        let (handle, t) = qp.cast_ray(&Ray::new(origin, dir), max_t, true)?;
        let data = self
            .physics
            .colliders
            .get(handle)
            .map_or(0, |c| c.user_data);
        let (material, index) = untag(data);
        Some(Hit { t, material, index })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::garden::GardenSpec;

    #[test]
    fn rays_hit_plants_and_ground_with_the_right_tags() {
        let g = Garden::generate(
            &GardenSpec {
                gap_probability: 0.0,
                ..GardenSpec::default()
            },
            4,
        )
        .unwrap();
        let p = g.plants[10].clone();
        let w = World::new(g);
        // Straight down from above a plant's crown: a leaf or a branch.
        let top = p.base + Vec3::new(0.0, 0.0, 3.0);
        let down = Vec3::new(0.0, 0.0, -1.0);
        let hit = w.cast(top, down, 10.0).unwrap();
        assert!(
            matches!(hit.material, Material::Leaf | Material::Bark),
            "{hit:?}"
        );
        // Down the middle of the corridor: the ground collider agrees with the terrain height.
        let c = w.garden.corridor_centre(7.3);
        let hit = w.cast(c + Vec3::new(0.0, 0.0, 2.0), down, 10.0).unwrap();
        if hit.material == Material::Soil {
            assert!((2.0 - hit.t).abs() < 1e-3, "{}", hit.t);
        }
        let hit = w.trace_plants(c + Vec3::new(0.0, 0.0, 2.0), down, 1.9);
        assert!(hit.is_none_or(|h| h.material == Material::Weed));
    }
}
