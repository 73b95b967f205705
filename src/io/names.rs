//! Names read from input files (a `seqinfo.ini`'s `name` and `imDir`, folder and file stems,
//! `--name`) are data, not paths: crowdsort joins them to output folders the user gave, so a
//! name must be one plain path component. Anything with a path separator, a `.`/`..`
//! component, NUL or another control character is rejected with a message that says why,
//! rather than sanitised silently into a name the user did not choose.

/// Why `name` is not a plain file name, or `None` when it is one.
pub fn plain_name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        return Some("it is empty");
    }
    if name == "." || name == ".." {
        return Some("it is a relative path component");
    }
    if name.contains(['/', '\\']) {
        return Some("it contains a path separator");
    }
    if name.chars().any(char::is_control) {
        return Some("it contains NUL or a control character");
    }
    None
}

/// `name` when it is a plain file name, else an error naming `what` and the reason.
pub fn check_plain_name(name: &str, what: &str) -> crate::Result<()> {
    match plain_name_problem(name) {
        None => Ok(()),
        Some(why) => Err(crate::Error::Invalid(format!(
            "{what} {name:?} is not a plain name ({why}); names become file names in the \
             output folder"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_names_pass_and_paths_do_not() {
        for ok in [
            "MOT17-02-FRCNN",
            "TUD Campus",
            "séquence-1",
            ".hidden",
            "a..b",
        ] {
            assert_eq!(plain_name_problem(ok), None, "{ok}");
        }
        for (bad, why) in [
            ("", "empty"),
            ("..", "relative"),
            (".", "relative"),
            ("../etc", "separator"),
            ("a/b", "separator"),
            ("a\\b", "separator"),
            ("/abs", "separator"),
            ("nul\0byte", "control"),
            ("new\nline", "control"),
            ("esc\u{1b}[2J", "control"),
        ] {
            let p = plain_name_problem(bad).unwrap_or_else(|| panic!("{bad:?} passed"));
            assert!(p.contains(why), "{bad:?}: {p}");
        }
        let e = check_plain_name("../x", "sequence name")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("\"../x\"") && e.contains("path separator"),
            "{e}"
        );
    }
}
