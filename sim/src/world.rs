//! The Rapier world: ground and plants as colliders tagged with their material, and ray queries
//! through Rapier's query pipeline with leaf-gap see-through.
//!
//! A collider's `user_data` packs its [`Material`] (high 64 bits) and the index of its record in
//! the [`Garden`] (low 64 bits), so a hit maps straight back to colour and shape. The world is a
//! `PhysicsWorld`, so the robot of a later issue can be inserted as a rigid body beside the garden.

use crate::camera::Vec3;
use crate::garden::{Garden, Material};
use crate::noise::value3;
use rapier3d::parry::partitioning::{Bvh, BvhBuildStrategy, BvhNode};
use rapier3d::prelude::*;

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
    /// Static BVH over the plant and weed colliders (leaf = collider index, as in the broad
    /// phase), built once with the binned SAH strategy: the broad phase's incrementally inserted
    /// tree costs about twice as many node visits per ray, and the renderer only looks at the
    /// static garden (a robot added later stays out of the camera's view of the plants).
    render_bvh: Bvh,
    /// Per collider index: what the BVH leaf is, so the leaf test needs no collider lookup.
    parts: Vec<Part>,
}

/// A render BVH leaf.
#[derive(Clone, Copy)]
enum Part {
    /// Not a plant (ground, or an index without a collider).
    None,
    /// A leaf cluster or weed blob (index into `garden.blobs`).
    Ball {
        centre: Vec3,
        r2: f32,
        gap: f32,
        blob: u32,
        weed: bool,
    },
    /// A branch capsule (index into `garden.twigs`): segment a → a + ab, radius r.
    Twig {
        twig: u32,
        a: Vec3,
        ab: Vec3,
        r: f32,
    },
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

/// Entry distance of the unit ray o + t·d into the capsule around segment a → a + ab of radius
/// r (0 if o is inside; None if missed or behind). Analytic (cylinder body, then the end
/// spheres), the same surface as the Rapier capsule collider, without a collider lookup.
fn capsule_hit(o: Vec3, d: Vec3, a: Vec3, ab: Vec3, r: f32) -> Option<f32> {
    let baba = ab.dot(ab);
    CapsuleFrom::new(o, a, ab, r, baba).hit(d, baba, ab.dot(d))
}

/// The terms of [`capsule_hit`] that do not depend on the ray direction, so a bundle of rays
/// from one origin computes them once per capsule (same operations, so the same bits).
struct CapsuleFrom {
    oa: Vec3,
    ob: Vec3,
    baoa: f32,
    qc: f32,
    /// |oa|² − r² and |ob|² − r² (the end spheres).
    c0: f32,
    c1: f32,
    inside: bool,
}

impl CapsuleFrom {
    #[inline]
    fn new(o: Vec3, a: Vec3, ab: Vec3, r: f32, baba: f32) -> CapsuleFrom {
        let oa = o - a;
        let baoa = ab.dot(oa);
        let oaoa = oa.dot(oa);
        let qc = baba * oaoa - baoa * baoa - r * r * baba;
        // Inside: within r of the segment.
        let s = (baoa / baba.max(1e-12)).clamp(0.0, 1.0);
        let rel = oa - ab * s;
        let ob = o - (a + ab);
        CapsuleFrom {
            oa,
            ob,
            baoa,
            qc,
            c0: oaoa - r * r,
            c1: ob.dot(ob) - r * r,
            inside: rel.dot(rel) <= r * r,
        }
    }

    /// The hit along unit direction `d`; `bard` = ab · d.
    #[inline]
    fn hit(&self, d: Vec3, baba: f32, bard: f32) -> Option<f32> {
        if self.inside {
            return Some(0.0);
        }
        let (baoa, oa) = (self.baoa, self.oa);
        let rdoa = d.dot(oa);
        let qa = baba - bard * bard;
        let qb = baba * rdoa - baoa * bard;
        if qa > 1e-12 {
            let h = qb * qb - qa * self.qc;
            if h < 0.0 {
                return None;
            }
            let t = (-qb - h.sqrt()) / qa;
            let y = baoa + t * bard;
            if y > 0.0 && y < baba {
                return (t >= 0.0).then_some(t);
            }
        }
        // An end sphere: the one on the side the body test left from.
        let mut best: Option<f32> = None;
        for (c, cc) in [(oa, self.c0), (self.ob, self.c1)] {
            let b = d.dot(c);
            let h = b * b - cc;
            if h >= 0.0 {
                let t = -b - h.sqrt();
                if t >= 0.0 && best.is_none_or(|x| t < x) {
                    best = Some(t);
                }
            }
        }
        best
    }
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
        let mut parts = Vec::new();
        let mut leaves = Vec::new();
        for (handle, co) in physics.colliders.iter() {
            let k = handle.into_raw_parts().0 as usize;
            if parts.len() <= k {
                parts.resize(k + 1, Part::None);
            }
            let (material, index) = untag(co.user_data);
            let part = match material {
                Material::Leaf | Material::Weed => match garden.blobs.get(index) {
                    Some(b) => Part::Ball {
                        centre: b.centre,
                        r2: b.radius * b.radius,
                        gap: b.gap,
                        blob: index as u32,
                        weed: material == Material::Weed,
                    },
                    None => Part::None,
                },
                Material::Bark => match garden.twigs.get(index) {
                    Some(tw) => Part::Twig {
                        twig: index as u32,
                        a: tw.a,
                        ab: tw.b - tw.a,
                        r: tw.radius,
                    },
                    None => Part::None,
                },
                Material::Soil => Part::None,
            };
            if let Some(slot) = parts.get_mut(k) {
                *slot = part;
            }
            if !matches!(part, Part::None) {
                leaves.push((k, co.compute_aabb()));
            }
        }
        let render_bvh = Bvh::from_iter(BvhBuildStrategy::Binned, leaves);
        World {
            physics,
            ground,
            garden,
            render_bvh,
            parts,
        }
    }

    /// The query pipeline the renderer casts through: Rapier's pipeline over this world's
    /// colliders, with the static plant BVH in place of the broad phase's tree.
    pub fn plant_query_pipeline(&self) -> QueryPipeline<'_> {
        QueryPipeline {
            dispatcher: self.physics.narrow_phase.query_dispatcher(),
            bvh: &self.render_bvh,
            bodies: &self.physics.bodies,
            colliders: &self.physics.colliders,
            filter: QueryFilter::default().exclude_collider(self.ground),
        }
    }

    /// First plant/weed surface along the unit ray within `max_t`, passing through leaf gaps.
    /// The ground is not tested (the renderer intersects the terrain analytically; see
    /// [`World::cast`] for a query that includes it).
    ///
    /// One best-first traversal of the pipeline's BVH: a leaf cluster whose entry point falls in a
    /// leaf gap is simply not a hit for this ray, so the traversal goes on to whatever lies behind
    /// it (no restart from the root per gap, no skip limit). The result is a pure function of the
    /// ray, so shadows, views and thread counts agree.
    pub fn trace_plants(&self, origin: Vec3, dir: Vec3, max_t: f32) -> Option<Hit> {
        let qp = self.plant_query_pipeline();
        let ray = Ray::new(origin, dir);
        let (id, t) = qp
            .bvh
            .cast_ray(&ray, max_t, |id, best| self.leaf_hit(id, &ray, best))?;
        self.hit_of(id, t)
    }

    /// [`World::trace_plants`] for a bundle of rays from one origin (a tile of pixels) inside the
    /// pyramid spanned by the four unit `corners` (in order around it): `rays` holds (unit
    /// direction, max_t), `hits` receives one result per ray. One near-first traversal of the
    /// pipeline's BVH serves the whole bundle: a node is entered when it meets the pyramid (a
    /// centimetre of slack) nearer than the farthest ray's current best hit, and each leaf is
    /// tested against the rays it can still improve. Ties go to the smaller collider index, so
    /// each result is a pure function of its ray, whatever bundle it came in.
    pub fn trace_tile(
        &self,
        origin: Vec3,
        corners: [Vec3; 4],
        rays: &[(Vec3, f32)],
        hits: &mut Vec<Option<Hit>>,
    ) {
        use std::cell::{Cell, RefCell};
        let centre = corners[0] + corners[1] + corners[2] + corners[3];
        let mut planes = [Vec3::ZERO; 4];
        for (k, plane) in planes.iter_mut().enumerate() {
            let n = corners[k].cross(corners[(k + 1) % 4]);
            let n = if n.dot(centre) < 0.0 { -n } else { n };
            *plane = n.normalize_or_zero();
        }
        let best: RefCell<Vec<(f32, u32)>> =
            RefCell::new(rays.iter().map(|&(_, m)| (m, u32::MAX)).collect());
        let limit = Cell::new(rays.iter().fold(0.0f32, |a, &(_, m)| a.max(m)));
        let node_cost = |node: &BvhNode, _: f32| -> f32 {
            let (lo, hi) = (node.mins() - origin, node.maxs() - origin);
            let near = Vec3::new(
                lo.x.max(0.0).max(-hi.x),
                lo.y.max(0.0).max(-hi.y),
                lo.z.max(0.0).max(-hi.z),
            );
            let d2 = near.dot(near);
            let l = limit.get();
            if d2 > l * l {
                return f32::MAX;
            }
            for n in &planes {
                let p = Vec3::new(
                    if n.x > 0.0 { hi.x } else { lo.x },
                    if n.y > 0.0 { hi.y } else { lo.y },
                    if n.z > 0.0 { hi.z } else { lo.z },
                );
                if n.dot(p) < -0.01 {
                    return f32::MAX;
                }
            }
            // Squared distance orders nodes the same way as the distance.
            d2
        };
        let seed = self.garden.texture_seed;
        let leaf = |id: u32, _: f32| -> Option<f32> {
            let mut best = best.borrow_mut();
            let mut changed = false;
            match self.parts.get(id as usize) {
                Some(&Part::Ball {
                    centre, r2, gap, ..
                }) => {
                    // The ray-ball test of leaf_hit with the per-ball terms hoisted out of the
                    // loop over rays.
                    let oc = origin - centre;
                    let c = oc.dot(oc) - r2;
                    let lb = (oc.length() - r2.sqrt()).max(0.0);
                    for (&(dir, _), b) in rays.iter().zip(best.iter_mut()) {
                        if lb > b.0 {
                            continue;
                        }
                        let bq = oc.dot(dir);
                        let disc = bq * bq - c;
                        if disc < 0.0 {
                            continue;
                        }
                        let sq = disc.sqrt();
                        if -bq + sq < 0.0 {
                            continue;
                        }
                        let t = (-bq - sq).max(0.0);
                        if nearer(t, id, *b) && !is_gap(origin + dir * t, gap, seed) {
                            *b = (t, id);
                            changed = true;
                        }
                    }
                }
                Some(&Part::Twig { a, ab, r, .. }) => {
                    // leaf_hit's capsule test with the origin's terms worked out once.
                    let baba = ab.dot(ab);
                    let from = CapsuleFrom::new(origin, a, ab, r, baba);
                    for (&(dir, _), b) in rays.iter().zip(best.iter_mut()) {
                        if let Some(t) = from.hit(dir, baba, ab.dot(dir))
                            && t <= b.0
                            && nearer(t, id, *b)
                        {
                            *b = (t, id);
                            changed = true;
                        }
                    }
                }
                _ => {}
            }
            if changed {
                limit.set(best.iter().fold(0.0f32, |a, b| a.max(b.0)));
            }
            None
        };
        let _ = self.render_bvh.find_best(f32::MAX, node_cost, leaf);
        self.collect_hits(best.into_inner(), hits);
    }

    /// [`World::trace_tile`] for parallel rays (a block of shadow-map texels): all rays share
    /// the unit direction `dir` and start on one plane perpendicular to it; `rays` holds
    /// (origin, max_t) and `corners` the origins of the block's four corner rays, in order
    /// around it. Same hits as [`World::trace_plants`] per ray, ties to the smaller index.
    pub fn trace_parallel(
        &self,
        dir: Vec3,
        corners: [Vec3; 4],
        rays: &[(Vec3, f32)],
        hits: &mut Vec<Option<Hit>>,
    ) {
        use std::cell::{Cell, RefCell};
        let centroid = (corners[0] + corners[1] + corners[2] + corners[3]) * 0.25;
        let mut planes = [(Vec3::ZERO, 0.0f32); 4];
        for (k, plane) in planes.iter_mut().enumerate() {
            let a = corners[k];
            let n = (corners[(k + 1) % 4] - a).cross(dir);
            let n = if n.dot(centroid - a) < 0.0 { -n } else { n };
            let n = n.normalize_or_zero();
            *plane = (n, n.dot(a));
        }
        let o0 = corners[0];
        let best: RefCell<Vec<(f32, u32)>> =
            RefCell::new(rays.iter().map(|&(_, m)| (m, u32::MAX)).collect());
        let limit = Cell::new(rays.iter().fold(0.0f32, |a, &(_, m)| a.max(m)));
        let node_cost = |node: &BvhNode, _: f32| -> f32 {
            let (lo, hi) = (node.mins(), node.maxs());
            // Nearest point of the box along the rays (they all start on one plane ⟂ dir).
            let near = Vec3::new(
                if dir.x > 0.0 { lo.x } else { hi.x },
                if dir.y > 0.0 { lo.y } else { hi.y },
                if dir.z > 0.0 { lo.z } else { hi.z },
            );
            let t = (near - o0).dot(dir);
            if t > limit.get() {
                return f32::MAX;
            }
            for &(n, off) in &planes {
                let p = Vec3::new(
                    if n.x > 0.0 { hi.x } else { lo.x },
                    if n.y > 0.0 { hi.y } else { lo.y },
                    if n.z > 0.0 { hi.z } else { lo.z },
                );
                if n.dot(p) - off < -0.01 {
                    return f32::MAX;
                }
            }
            t.max(0.0)
        };
        let seed = self.garden.texture_seed;
        let leaf = |id: u32, _: f32| -> Option<f32> {
            let mut best = best.borrow_mut();
            let mut changed = false;
            match self.parts.get(id as usize) {
                Some(&Part::Ball {
                    centre, r2, gap, ..
                }) => {
                    let lb = ((centre - o0).dot(dir) - r2.sqrt()).max(0.0);
                    for (&(o, _), b) in rays.iter().zip(best.iter_mut()) {
                        if lb > b.0 {
                            continue;
                        }
                        let oc = o - centre;
                        let bq = oc.dot(dir);
                        let disc = bq * bq - (oc.dot(oc) - r2);
                        if disc < 0.0 {
                            continue;
                        }
                        let sq = disc.sqrt();
                        if -bq + sq < 0.0 {
                            continue;
                        }
                        let t = (-bq - sq).max(0.0);
                        if nearer(t, id, *b) && !is_gap(o + dir * t, gap, seed) {
                            *b = (t, id);
                            changed = true;
                        }
                    }
                }
                Some(&Part::Twig { a, ab, r, .. }) => {
                    // leaf_hit's capsule test with the direction's terms worked out once, and
                    // rays skipped whose best hit is nearer than the capsule's bounding ball
                    // (with a millimetre plus 0.1 % of slack, far above the rounding error of
                    // the test, so no hit it would find is skipped).
                    let baba = ab.dot(ab);
                    let bard = ab.dot(dir);
                    let m = a + ab * 0.5;
                    let lb = (m - o0).dot(dir) - (0.5 * baba.sqrt() + r);
                    let lb = lb - 1e-3 * (1.0 + lb.abs());
                    for (&(o, _), b) in rays.iter().zip(best.iter_mut()) {
                        if lb > b.0 {
                            continue;
                        }
                        if let Some(t) = CapsuleFrom::new(o, a, ab, r, baba).hit(dir, baba, bard)
                            && t <= b.0
                            && nearer(t, id, *b)
                        {
                            *b = (t, id);
                            changed = true;
                        }
                    }
                }
                _ => {}
            }
            if changed {
                limit.set(best.iter().fold(0.0f32, |a, b| a.max(b.0)));
            }
            None
        };
        let _ = self.render_bvh.find_best(f32::MAX, node_cost, leaf);
        self.collect_hits(best.into_inner(), hits);
    }

    /// Distance to collider `id` along `ray` if it is a plant part hit before `best` (a leaf
    /// cluster entered through a leaf gap does not count).
    fn leaf_hit(&self, id: u32, ray: &Ray, best: f32) -> Option<f32> {
        match *self.parts.get(id as usize)? {
            Part::None => None,
            Part::Ball {
                centre, r2, gap, ..
            } => {
                let oc = ray.origin - centre;
                let b = oc.dot(ray.dir);
                let c = oc.dot(oc) - r2;
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                if -b + sq < 0.0 {
                    return None;
                }
                // Inside the ball (solid cast): the hit is at the origin.
                let t = (-b - sq).max(0.0);
                if t > best || is_gap(ray.origin + ray.dir * t, gap, self.garden.texture_seed) {
                    return None;
                }
                Some(t)
            }
            Part::Twig { a, ab, r, .. } => {
                capsule_hit(ray.origin, ray.dir, a, ab, r).filter(|&t| t <= best)
            }
        }
    }

    /// Turns the per-ray (distance, collider) bests of a bundle into hits;
    /// `u32::MAX` marks a ray that hit nothing.
    fn collect_hits(&self, best: Vec<(f32, u32)>, hits: &mut Vec<Option<Hit>>) {
        hits.clear();
        hits.extend(best.into_iter().map(|(t, id)| {
            if id == u32::MAX {
                None
            } else {
                self.hit_of(id, t)
            }
        }));
    }

    fn hit_of(&self, id: u32, t: f32) -> Option<Hit> {
        match *self.parts.get(id as usize)? {
            Part::Ball { blob, weed, .. } => Some(Hit {
                t,
                material: if weed { Material::Weed } else { Material::Leaf },
                index: blob as usize,
            }),
            Part::Twig { twig, .. } => Some(Hit {
                t,
                material: Material::Bark,
                index: twig as usize,
            }),
            Part::None => None,
        }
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

/// Whether a hit at `t` on collider `id` beats the best so far `b`: nearer,
/// or as near on a smaller collider index, so bundles and single rays agree
/// and the bytes never depend on traversal order.
#[inline]
fn nearer(t: f32, id: u32, b: (f32, u32)) -> bool {
    t < b.0 || (t == b.0 && id < b.1)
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

    #[test]
    fn capsule_hit_agrees_with_the_rapier_capsule() {
        let mut rng = crate::noise::Rng::new(3);
        let mut hits = 0;
        for _ in 0..5000 {
            let a = Vec3::new(
                rng.range(-0.3, 0.3),
                rng.range(-0.3, 0.3),
                rng.range(0.5, 1.0),
            );
            let b = a + Vec3::new(
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
                rng.range(-0.4, 0.4),
            );
            let r = rng.range(0.003, 0.05);
            let o = Vec3::new(
                rng.range(-2.0, -1.0),
                rng.range(-0.5, 0.5),
                rng.range(0.2, 1.4),
            );
            let target = a
                + (b - a) * rng.range(-0.2, 1.2)
                + Vec3::new(rng.normal(), rng.normal(), rng.normal()) * (r * 0.7);
            let d = (target - o).normalize();
            let shape = ColliderBuilder::capsule_from_endpoints(a, b, r).build();
            let want = shape
                .shape()
                .cast_ray(shape.position(), &Ray::new(o, d), 100.0, true);
            let got = capsule_hit(o, d, a, b - a, r);
            let surface = |t: f32| {
                let p = o + d * t;
                let s = ((p - a).dot(b - a) / (b - a).dot(b - a)).clamp(0.0, 1.0);
                (p - (a + (b - a) * s)).length() - r
            };
            match (want, got) {
                (Some(w), Some(g)) => {
                    // Ours is analytic (to f32 rounding); Rapier's capsule cast is iterative and looser.
                    assert!(surface(g).abs() < 5e-4, "{g}: {}", surface(g));
                    assert!((w - g).abs() < 5e-3, "{w} vs {g}");
                    hits += 1;
                }
                (None, None) => {}
                // Grazing rays may round either way.
                (w, g) => {
                    let t = w.or(g).unwrap_or(0.0);
                    assert!(surface(t).abs() < 2e-3, "{w:?} vs {g:?}");
                }
            }
        }
        assert!(hits > 1000, "{hits}");
    }

    #[test]
    fn tile_traversal_finds_what_single_rays_find() {
        // Summer (mostly leaf balls) and winter (tens of thousands of thin capsules).
        for season in [crate::garden::Season::Summer, crate::garden::Season::Winter] {
            bundles_agree_with_single_rays(season);
        }
    }

    fn bundles_agree_with_single_rays(season: crate::garden::Season) {
        use crate::camera::{Camera, CameraPose, Intrinsics};
        let spec = GardenSpec {
            season,
            ..GardenSpec::default()
        };
        let g = Garden::generate(&spec, 8).unwrap();
        let w = World::new(g);
        let c = w.garden.corridor_centre(5.0);
        let cam = Camera::new(
            Intrinsics::default(),
            CameraPose {
                position: c + Vec3::new(0.0, 0.1, 0.55),
                yaw: 0.05,
                pitch: 18f32.to_radians(),
                roll: 0.01,
            },
        )
        .unwrap();
        let o = cam.pose.position;
        let (mut plants, mut hits) = (0, Vec::new());
        // Tiles of several shapes, including clipped ones, across the whole image.
        for (tx, ty, tw, th) in [
            (0, 0, 8, 8),
            (200, 60, 8, 8),
            (408, 200, 8, 8),
            (37, 111, 5, 3),
        ] {
            for (y0, x0) in (0..26).flat_map(|k| [(ty.min(200) as usize, (tx + k * 16) % 408)]) {
                let (x1, y1) = (x0 + tw, (y0 + th).min(208));
                let mut rays = Vec::new();
                for y in y0..y1 {
                    for x in x0..x1 {
                        let d = cam.pixel_ray(x, y);
                        let tg = w.garden.terrain.intersect(o, d, 60.0).unwrap_or(60.0);
                        rays.push((d, tg));
                    }
                }
                let corners = [
                    cam.pixel_ray(x0, y0),
                    cam.pixel_ray(x1 - 1, y0),
                    cam.pixel_ray(x1 - 1, y1 - 1),
                    cam.pixel_ray(x0, y1 - 1),
                ];
                w.trace_tile(o, corners, &rays, &mut hits);
                for (&(d, m), h) in rays.iter().zip(&hits) {
                    assert_eq!(*h, w.trace_plants(o, d, m));
                    plants += usize::from(h.is_some());
                }
            }
        }
        assert!(plants > 100, "{plants}");
        // Parallel rays (shadow-map blocks) from a plane above the garden, sun low and high.
        for sun in [Vec3::new(0.3, 0.8, 0.5), Vec3::new(-0.2, 0.1, 0.97)] {
            let sun = sun.normalize();
            let su = sun.cross(Vec3::Z).normalize();
            let sv = sun.cross(su).normalize();
            let q = c + sun * 6.0;
            let mut hit_some = 0;
            for blk in 0..40 {
                let (a0, b0) = (-2.0 + 0.1 * blk as f32, -1.5 + 0.07 * blk as f32);
                let org = |i: usize, j: usize| {
                    q + su * (a0 + 0.03 * i as f32) + sv * (b0 + 0.03 * j as f32)
                };
                let rays: Vec<(Vec3, f32)> = (0..4)
                    .flat_map(|j| (0..4).map(move |i| (i, j)))
                    .map(|(i, j)| (org(i, j), 12.0))
                    .collect();
                let corners = [org(0, 0), org(3, 0), org(3, 3), org(0, 3)];
                w.trace_parallel(-sun, corners, &rays, &mut hits);
                for (&(o, m), h) in rays.iter().zip(&hits) {
                    assert_eq!(*h, w.trace_plants(o, -sun, m));
                    hit_some += usize::from(h.is_some());
                }
            }
            assert!(hit_some > 50, "{hit_some}");
        }
    }
}
