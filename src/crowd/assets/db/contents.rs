//! What the asset database holds, decoded: the types every other part of it shares.

use crate::crowd::assets::accessory::Accessory;
use crate::crowd::assets::animation::Clip;
use crate::crowd::assets::body::HumanTemplate;
use crate::crowd::assets::impostor::{ImpostorAnimation, ViewLayout};
use crate::crowd::assets::motion_kit::{Catalogue, MotionKitTable, TemplateAnimations};
use crate::crowd::assets::skinning::RigidAnimation;

/// One template with its three animation lists, in the catalogue's order.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateAssets {
    /// The template: skeleton, LOD meshes, appearance sets, accessory table.
    pub template: HumanTemplate,
    /// Its skeletal animations, one per motion kit, in the catalogue's skeletal order.
    pub skeletal: Vec<Clip>,
    /// Its rigid animations (keyframed meshes), in the catalogue's rigid order.
    pub rigid: Vec<RigidAnimation>,
    /// Its impostor animations (views per keyframe), in the catalogue's impostor order.
    pub impostor: Vec<ImpostorAnimation>,
}

/// Everything the database holds, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct Assets {
    /// The motion kits and their 4-D table.
    pub kits: MotionKitTable,
    /// The animation lists every template holds (derived from the kits and the rows).
    pub catalogue: Catalogue,
    /// The human templates with their animations, in template id order.
    pub templates: Vec<TemplateAssets>,
    /// The accessory meshes; an accessory's id is its index here.
    pub accessories: Vec<Accessory>,
    /// How the views of every impostor keyframe are laid out.
    pub impostor_layout: ViewLayout,
}

/// The names of a template's three lists (for rule 1).
#[must_use]
pub fn template_names(t: &TemplateAssets) -> TemplateAnimations<'_> {
    TemplateAnimations {
        template: &t.template.name,
        skeletal: t.skeletal.iter().map(|c| c.name.as_str()).collect(),
        rigid: t.rigid.iter().map(|c| c.clip_name.as_str()).collect(),
        impostor: t.impostor.iter().map(|c| c.clip_name.as_str()).collect(),
    }
}
