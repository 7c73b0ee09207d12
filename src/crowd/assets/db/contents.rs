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
    pub template: HumanTemplate,
    pub skeletal: Vec<Clip>,
    pub rigid: Vec<RigidAnimation>,
    pub impostor: Vec<ImpostorAnimation>,
}

/// Everything the database holds, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct Assets {
    pub kits: MotionKitTable,
    /// The animation lists every template holds (derived from the kits and the rows).
    pub catalogue: Catalogue,
    pub templates: Vec<TemplateAssets>,
    /// The accessory meshes; an accessory's id is its index here.
    pub accessories: Vec<Accessory>,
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
