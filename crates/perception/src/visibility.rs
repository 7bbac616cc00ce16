//! The visibility rule, and how it differs from AI2-THOR's.
//!
//! **Rule.** An object is visible in a frame when at least one of its pixels is in the frame
//! (it is then the nearest surface along that pixel's ray, so unoccluded) and it is near
//! enough: with [`VisibilityRule::ObjectExtent`] (the default) its box comes within
//! `visibility_distance` (1.5 m, [`crate::PerceptionConfig::visibility_distance`]) of the
//! agent's vertical axis, measured horizontally; with [`VisibilityRule::SeenPoint`] the
//! surface point seen through one of its pixels does. The `Floor` object is visible when a
//! floor pixel is (its extent contains the agent). [`crate::Detection::horizontal_distance`]
//! keeps the distance the rule compared, so `visible ⇔ horizontal_distance ≤
//! visibility_distance`, and visibility is monotone in the threshold.
//!
//! **AI2-THOR** (`visible` in its object metadata) gathers the objects whose colliders overlap
//! a capsule of radius `visibilityDistance` around the agent (hence the object-extent rule),
//! then tests a handful of hand-placed *visibility points* per object: a point counts when it
//! projects into the viewport and a physics ray from the camera reaches it unobstructed.
//! Differences we cannot avoid:
//!
//! - We have boxes, not meshes: box silhouettes are larger than the objects (a chair's box
//!   hides what is seen through its legs), and open receptacles are approximated (see
//!   [`crate::BoxScene`]).
//! - We test every pixel, not the visibility points, so an object whose points are hidden
//!   while another part shows differs (drawers, cabinets and the floor most often).
//! - A pixel samples one ray; objects thinner than a pixel can be missed at low resolution.
//! - There are no walls except the room shell, no doors and no transparency.
//!
//! `docs/PERCEPTION.md` reports the agreement with AI2-THOR's flags over all 120 scenes
//! (precision 0.854, recall 0.947 at 300 px with the defaults).
//!
//! [`VisibilityRule::ObjectExtent`]: crate::VisibilityRule::ObjectExtent
//! [`VisibilityRule::SeenPoint`]: crate::VisibilityRule::SeenPoint
