//! Pictures on the rough terrain: the whole heightfield (2.4 million
//! samples at the task's size) is too much to draw every frame in software
//! GL (414 ms a 320x240 frame here), so the renderer gets a copy of the
//! model whose heightfield is only the ground near the robot, and a copy
//! of the robot's state each frame. When the robot walks out of the middle
//! of the window, the window moves with it.

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::traits::ModelType;
use randpol_terrain::MujocoHfield;
use std::sync::Arc;

use crate::{Go2Renderer, ViewError};

/// Half the side of the drawn ground square (m): beyond it, seen from the
/// follow camera, the ground is a few pixels; past its edge is the sky.
pub const CROP_HALF_M: f64 = 6.0;

/// The render-only model and data of one robot on a cropped heightfield.
pub struct CroppedTerrain {
    /// The whole map, shared by the robots filmed on it (millions of samples).
    full: Arc<MujocoHfield>,
    model: Arc<MjModel>,
    data: Option<MjData<Arc<MjModel>>>,
    /// The window's centre (world x, y).
    center: [f64; 2],
    floor_geom: usize,
    root_qpos_adr: usize,
}

impl CroppedTerrain {
    /// The ground of `full` around `xy`.
    pub fn new(full: Arc<MujocoHfield>, xy: [f64; 2]) -> Result<Self, ViewError> {
        let crop = full.crop(xy, CROP_HALF_M);
        let go2 = randpol_go2::env::hfield_model(&crop).map_err(ViewError)?;
        let (floor_geom, root_qpos_adr) = (go2.ids.floor_geom, go2.ids.root_qpos_adr);
        let model = Arc::new(go2.model);
        Ok(Self {
            data: Some(MjData::new(model.clone())),
            full,
            model,
            center: xy,
            floor_geom,
            root_qpos_adr,
        })
    }

    /// The model to build the renderer with.
    pub fn model(&self) -> &MjModel {
        &self.model
    }

    /// Copies `src`'s state (same joints) into the render data, moves the
    /// window first if the robot has left its middle half (re-uploading
    /// the heightfield to `renderer`), and returns the data to render.
    pub fn track<M: ModelType>(
        &mut self,
        src: &MjData<M>,
        renderer: &mut Go2Renderer,
    ) -> Result<&mut MjData<Arc<MjModel>>, ViewError> {
        let q = src.qpos();
        let xy = [q[self.root_qpos_adr], q[self.root_qpos_adr + 1]];
        let off = (xy[0] - self.center[0])
            .abs()
            .max((xy[1] - self.center[1]).abs());
        if off > CROP_HALF_M / 2.0 {
            self.recenter(xy, renderer)?;
        }
        let data = self.data.as_mut().expect("data outside recenter");
        data.qpos_mut().copy_from_slice(src.qpos());
        data.qvel_mut().copy_from_slice(src.qvel());
        // Poses, and the subtree centres of mass the tracking camera aims
        // at; no collision or dynamics (the env has done the physics).
        data.kinematics();
        data.com_pos();
        Ok(data)
    }

    fn recenter(&mut self, xy: [f64; 2], renderer: &mut Go2Renderer) -> Result<(), ViewError> {
        let crop = self.full.crop(xy, CROP_HALF_M);
        // The data holds the other reference to the model: drop it, change
        // the model in place, and make new data on it.
        self.data = None;
        let model = Arc::get_mut(&mut self.model)
            .ok_or_else(|| ViewError("the cropped terrain's model is shared".into()))?;
        let n = crop.nrow * crop.ncol;
        let adr = usize::try_from(model.hfield_adr()[0]).map_err(|e| ViewError(e.to_string()))?;
        let fits = model.hfield_nrow()[0] as usize == crop.nrow
            && model.hfield_ncol()[0] as usize == crop.ncol;
        if fits {
            model.hfield_data_mut()[adr..adr + n].copy_from_slice(&crop.data);
            model.geom_pos_mut()[self.floor_geom] = crop.pos;
            renderer.reload_heightfield(&self.model)?;
        } else {
            // Clamped at the map's edge to another shape: a new model, for
            // which the renderer rebuilds its context at the next frame.
            let go2 = randpol_go2::env::hfield_model(&crop).map_err(ViewError)?;
            self.model = Arc::new(go2.model);
        }
        self.data = Some(MjData::new(self.model.clone()));
        self.center = xy;
        Ok(())
    }
}
