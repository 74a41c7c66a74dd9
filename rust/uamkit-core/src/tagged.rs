//! [`tagged_config!`]: the TOML form of a configuration that is one of several kinds.

/// Declares a configuration enum whose TOML table names its kind in `type`
/// (`[trajectory] type = "circle"`): variants in kebab-case, and an unknown field of a
/// variant refused (`deny_unknown_fields`), with serde (feature `serde`) and a JSON schema
/// (feature `schema`). The enum keeps its own docs and derives; the macro adds only this
/// rule, so that every such table of a scenario reads and fails the same way.
macro_rules! tagged_config {
    ($(#[$meta:meta])* $vis:vis enum $name:ident { $($body:tt)* }) => {
        $(#[$meta])*
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[cfg_attr(
            feature = "serde",
            serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)
        )]
        $vis enum $name { $($body)* }
    };
}
