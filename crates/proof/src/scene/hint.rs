//! "Did you mean …?" hints for misspelt scene keys and values.
//!
//! In: the word a user wrote and the words that would have been valid. Out: the nearest
//! valid word by edit distance (optimal string alignment: a swap of two neighbours costs
//! one, as in `widht`), when it is near enough to be a plausible typo — at most one edit per
//! three letters, at least one. Case is ignored for the distance, so `Phong` suggests
//! `phong`. Used by the scene file's validation ([`super::file`]) for unknown keys (the
//! `serde` message of `deny_unknown_fields`, rewritten) and unknown enum values.

/// The valid word nearest to `word`, if it is a plausible misspelling of it; ties go to the
/// earlier candidate.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let lower = word.to_lowercase();
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (strsim::osa_distance(&lower, &c.to_lowercase()), c))
        .filter(|&(d, c)| d <= limit && c != word)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// `; did you mean `X`?` (with the given quote on both sides of `X`), or nothing.
pub fn suggestion<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
    quote: &str,
) -> String {
    match nearest(word, candidates) {
        Some(c) => format!("; did you mean {quote}{c}{quote}?"),
        None => String::new(),
    }
}

/// The tables of a scene file, each by the keys it allows (the fields of its raw struct in
/// `file.rs`, in declaration order, as `serde` lists them), so that an unknown key's error
/// can say in which table it is.
pub const TABLES: &[(&str, &[&str])] = &[
    (
        "the top level",
        &[
            "image", "camera", "shading", "filter", "opp", "lights", "objects",
        ],
    ),
    ("[image]", &["width", "height", "background", "encoding"]),
    (
        "[camera]",
        &[
            "projection",
            "eye",
            "target",
            "up",
            "fov_y_deg",
            "height",
            "near",
            "far",
        ],
    ),
    (
        "[shading]",
        &[
            "model",
            "normalize",
            "ambient",
            "two_sided",
            "viewer_at_infinity",
            "power_lut",
            "position",
        ],
    ),
    ("[filter]", &["kind", "intersection_aa"]),
    ("[opp]", &["classifier"]),
    ("[[lights]]", &["kind", "to_light", "position", "intensity"]),
    (
        "[[objects]]",
        &[
            "mesh",
            "subdivisions",
            "triangles",
            "lines",
            "width_px",
            "cull_back_faces",
            "transform",
            "material",
        ],
    ),
    (
        "an object's transform",
        &["translate", "rotate_deg", "scale"],
    ),
    ("an object's material", &["kd", "ks", "m", "opacity"]),
];

/// Rewrites `serde`'s `unknown field `X`, expected one of `a`, `b`` (or `expected `a``)
/// as `unknown key `X` in TABLE; did you mean `a`?` — or, when no key is near, with the
/// list of valid keys. Other messages come back unchanged.
pub fn unknown_key_message(message: &str) -> String {
    let Some(rest) = message.strip_prefix("unknown field `") else {
        return message.to_string();
    };
    let Some((key, expected)) = rest.split_once('`') else {
        return message.to_string();
    };
    // The valid keys are the quoted words after the key: every other piece between '`'s.
    let valid: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let table = TABLES
        .iter()
        .find(|(_, keys)| *keys == valid.as_slice())
        .map_or("this table", |(name, _)| name);
    match nearest(key, valid.iter().copied()) {
        Some(near) => format!("unknown key `{key}` in {table}; did you mean `{near}`?"),
        None => {
            let list: Vec<String> = valid.iter().map(|k| format!("`{k}`")).collect();
            format!(
                "unknown key `{key}` in {table} (valid keys: {})",
                list.join(", ")
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_their_word() {
        let keys = ["mesh", "subdivisions", "triangles", "lines", "width_px"];
        assert_eq!(nearest("subdivison", keys), Some("subdivisions"));
        assert_eq!(nearest("widht_px", keys), Some("width_px"));
        assert_eq!(nearest("Mesh", keys), Some("mesh"));
        assert_eq!(nearest("tnt", ["box", "tent", "center"]), Some("tent"));
        assert_eq!(
            nearest("fast_phong", ["phong", "fast-phong"]),
            Some("fast-phong")
        );
    }

    #[test]
    fn unrelated_words_get_no_hint() {
        assert_eq!(nearest("colour", ["mesh", "triangles", "lines"]), None);
        assert_eq!(nearest("x", ["box", "tent"]), None);
        assert_eq!(suggestion("zzzz", ["box", "tent"], "\""), "");
    }

    #[test]
    fn serde_messages_are_rewritten() {
        let m = unknown_key_message(
            "unknown field `subdivison`, expected one of `mesh`, `subdivisions`, `triangles`, \
             `lines`, `width_px`, `cull_back_faces`, `transform`, `material`",
        );
        assert_eq!(
            m,
            "unknown key `subdivison` in [[objects]]; did you mean `subdivisions`?"
        );
        let m = unknown_key_message("unknown field `clasifier`, expected `classifier`");
        assert_eq!(
            m,
            "unknown key `clasifier` in [opp]; did you mean `classifier`?"
        );
        let m = unknown_key_message("unknown field `zzz`, expected `classifier`");
        assert_eq!(m, "unknown key `zzz` in [opp] (valid keys: `classifier`)");
        assert_eq!(unknown_key_message("invalid type"), "invalid type");
    }
}
