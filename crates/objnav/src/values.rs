//! clap value parsers that list the possible values of the libraries' named enums in `--help`
//! and in errors, from the libraries' own name lists.

use std::str::FromStr;

use clap::builder::{PossibleValuesParser, TypedValueParser};

/// A parser of `T` that accepts exactly `names` (shown in `--help`) and parses them with
/// `T::from_str`.
pub(crate) fn named<T>(
    names: impl IntoIterator<Item = &'static str>,
) -> impl TypedValueParser<Value = T>
where
    T: FromStr + Clone + Send + Sync + 'static,
    T::Err: Into<Box<dyn std::error::Error + Send + Sync>>,
{
    PossibleValuesParser::new(names).try_map(|s| s.parse::<T>())
}

/// `--split`.
pub(crate) fn split() -> impl TypedValueParser<Value = scene_core::Split> {
    named(scene_core::Split::ALL.map(scene_core::Split::name))
}

/// `--part`.
pub(crate) fn part() -> impl TypedValueParser<Value = scene_core::SplitPart> {
    named(
        [
            scene_core::SplitPart::Train,
            scene_core::SplitPart::Val,
            scene_core::SplitPart::Test,
        ]
        .map(scene_core::SplitPart::name),
    )
}

#[cfg(test)]
mod tests {
    use clap::builder::TypedValueParser as _;

    #[test]
    fn named_values_parse_and_others_are_refused() {
        let cmd = clap::Command::new("t");
        let p = super::split();
        let ok = p
            .parse_ref(&cmd, None, std::ffi::OsStr::new("ithor"))
            .unwrap();
        assert_eq!(ok, scene_core::Split::Ithor);
        assert!(
            p.parse_ref(&cmd, None, std::ffi::OsStr::new("nope"))
                .is_err()
        );
        let part = super::part()
            .parse_ref(&cmd, None, std::ffi::OsStr::new("val"))
            .unwrap();
        assert_eq!(part, scene_core::SplitPart::Val);
    }
}
