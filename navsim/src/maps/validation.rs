//! The building validation set: fixed seeds of the building families ([`super::buildings`]),
//! each with fixed start/target pairs shipped in `maps/pairs/` (drawn by
//! [`crate::pairs::building_pairs`]). Training never uses these seeds: procedural training
//! worlds take seeds below [`FIRST_SEED`].

use super::generate::Family;

/// The building families.
pub const FAMILIES: [Family; 4] = [Family::House, Family::Shop, Family::Warehouse, Family::Hall];
/// The first validation seed; every seed from here on is held out from training.
pub const FIRST_SEED: u64 = 9001;
/// Maps per family in the validation set.
pub const MAPS_PER_FAMILY: u64 = 5;
/// The word that stands for the whole validation set wherever maps are listed (`--maps
/// maze,clutter,validation`).
pub const ALIAS: &str = "validation";

/// The validation maps' names, family by family: `house-9001`, ..., `hall-9005`.
pub fn names() -> Vec<String> {
    FAMILIES
        .iter()
        .flat_map(|f| (FIRST_SEED..FIRST_SEED + MAPS_PER_FAMILY).map(move |s| format!("{}-{s}", f.name())))
        .collect()
}

/// Whether `name` is a validation map.
pub fn is_validation(name: &str) -> bool {
    names().iter().any(|n| n == name)
}

/// The word that stands for the held-out obstacle courses (`--maps post-fields`).
pub const POST_FIELDS_ALIAS: &str = "post-fields";
/// Courses in the held-out post-field set.
pub const POST_FIELDS: u64 = 10;

/// The held-out obstacle courses' names: `posts-9001`, ..., `posts-9010`, each with 10 fixed
/// pairs shipped in `maps/pairs/` (drawn by [`crate::pairs::course_pairs`]).
pub fn post_field_names() -> Vec<String> {
    (FIRST_SEED..FIRST_SEED + POST_FIELDS).map(|s| format!("{}-{s}", Family::Posts.name())).collect()
}

/// `maps` with [`ALIAS`] and [`POST_FIELDS_ALIAS`] replaced by their maps' names.
pub fn expand(maps: &[String]) -> Vec<String> {
    maps.iter()
        .flat_map(|m| match m.as_str() {
            ALIAS => names(),
            POST_FIELDS_ALIAS => post_field_names(),
            _ => vec![m.clone()],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_alias_expands_to_twenty_held_out_maps_in_family_order() {
        let maps = expand(&["maze".into(), ALIAS.into()]);
        assert_eq!(maps.len(), 21);
        assert_eq!(
            (maps[0].as_str(), maps[1].as_str(), maps[20].as_str()),
            ("maze", "house-9001", "hall-9005")
        );
        assert!(is_validation("shop-9003") && !is_validation("shop-9000") && !is_validation("rooms-9001"));
        let courses = expand(&[POST_FIELDS_ALIAS.into()]);
        assert_eq!(
            (courses.len(), courses[0].as_str(), courses[9].as_str()),
            (10, "posts-9001", "posts-9010")
        );
    }
}
