//! Pictures compiled into the program, so that the presets that use them
//! (`atta-photo`, `atta-ir`) run from any folder: a scenario names one as
//! `builtin:NAME` wherever a picture's path goes (`floor.image`,
//! `body.sprite`). They are the files of `data/photos/` (photographs of
//! brick, grass and gravel from scikit-image, CC0; a fly and a woodlouse
//! from Tux Paint's stamps, GPL-2+), whose sources, licences and
//! measurements (`sprites.json`) `data/README.md` gives.

/// The built-in pictures: name and the file's bytes.
const PICTURES: &[(&str, &[u8])] = &[
    (
        "floor-brick.png",
        include_bytes!("../../../data/photos/floor-brick.png"),
    ),
    (
        "floor-grass.png",
        include_bytes!("../../../data/photos/floor-grass.png"),
    ),
    (
        "floor-gravel.png",
        include_bytes!("../../../data/photos/floor-gravel.png"),
    ),
    ("fly.png", include_bytes!("../../../data/photos/fly.png")),
    (
        "woodlouse.png",
        include_bytes!("../../../data/photos/woodlouse.png"),
    ),
];

/// The bytes of the built-in picture `name`, if there is one.
pub fn bytes(name: &str) -> Option<&'static [u8]> {
    PICTURES.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
}

/// The names of the built-in pictures.
pub fn names() -> Vec<&'static str> {
    PICTURES.iter().map(|(n, _)| *n).collect()
}
