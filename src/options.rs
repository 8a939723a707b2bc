//! What every stage's options share: one error shape for a bad option, and named option values
//! that parse and print through [`std::str::FromStr`] / [`std::fmt::Display`], serialize as
//! their names and list every value ([`NamedEnum::ALL`]), from which the command line builds
//! its parser and its `--help` list (the library itself does not depend on clap).
//!
//! A named option is declared once with [`named_enum!`](crate::named_enum): the variant list
//! with the name of each variant is the only table; the parser, the printer, the serde form,
//! the `--help` list of possible values and [`NamedEnum::ALL`] all come from it.

use thiserror::Error;

/// An option value that is out of its range or not one of the allowed names. Every stage's
/// error enum carries it as its `Option` variant, so a bad option reads the same everywhere:
/// `option energy = "foo": expected one of log2, stretch, ...`.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("option {option} = {value}: {reason}")]
pub struct OptionError {
    /// The option's name as in the options struct (and, with `-` for `_`, on the command line).
    pub option: &'static str,
    /// The value given, as text.
    pub value: String,
    /// What is allowed.
    pub reason: String,
}

impl OptionError {
    /// An option `option` whose `value` is not allowed, with the rule it breaks.
    pub(crate) fn new(
        option: &'static str,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        OptionError {
            option,
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Checks `ok`, or returns the [`OptionError`] for `option = value` with `reason`.
pub(crate) fn require(
    ok: bool,
    option: &'static str,
    value: impl std::fmt::Display,
    reason: &str,
) -> Result<(), OptionError> {
    if ok {
        Ok(())
    } else {
        Err(OptionError::new(option, value, reason))
    }
}

/// A closed set of named option values, declared with [`named_enum!`](crate::named_enum).
pub trait NamedEnum: Sized + Copy + 'static {
    /// The option's name in messages (e.g. `energy`).
    const OPTION: &'static str;
    /// Every value, in declaration order.
    const ALL: &'static [Self];
    /// The value's name (command line, JSON, Python).
    fn name(self) -> &'static str;
    /// The value called `s`, or an [`OptionError`] listing the allowed names.
    fn parse_name(s: &str) -> Result<Self, OptionError> {
        Self::ALL
            .iter()
            .copied()
            .find(|v| v.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|v| v.name()).collect();
                OptionError::new(
                    Self::OPTION,
                    format!("{s:?}"),
                    format!("expected one of {}", names.join(", ")),
                )
            })
    }
}

/// Declares a named option enum: `named_enum! { /// doc  pub enum E: "option" { /// doc  A = "a", ... } }`,
/// or `pub enum E: "option", default A { ... }` for one whose `Default` is A.
/// Generates the enum (`Debug, Clone, Copy, PartialEq, Eq, Hash`), [`NamedEnum`],
/// `Display`, `FromStr` (error [`OptionError`]) and `Serialize`/`Deserialize` as the name.
#[macro_export]
macro_rules! named_enum {
    // `pub enum E: "option", default A { ... }`: also `Default` (the value A).
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident : $option:literal, default $default:ident {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
    ) => {
        $crate::named_enum! {
            $(#[$meta])*
            $vis enum $name : $option {
                $( $(#[$vmeta])* $variant = $text ),+
            }
        }

        impl ::std::default::Default for $name {
            fn default() -> Self {
                $name::$default
            }
        }
    };
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident : $option:literal {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        // An enum of a stage's internals is declared `pub` in its private module.
        #[allow(unreachable_pub)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $crate::options::NamedEnum for $name {
            const OPTION: &'static str = $option;
            const ALL: &'static [Self] = &[$($name::$variant),+];
            fn name(self) -> &'static str {
                match self {
                    $($name::$variant => $text),+
                }
            }
        }

        #[allow(unreachable_pub)]
        impl $name {
            /// Every value, in declaration order.
            pub const ALL: &'static [Self] = <Self as $crate::options::NamedEnum>::ALL;

            /// The value's name (command line, JSON, Python).
            pub fn name(self) -> &'static str {
                <Self as $crate::options::NamedEnum>::name(self)
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $name {
            type Err = $crate::options::OptionError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                <Self as $crate::options::NamedEnum>::parse_name(s)
            }
        }

        impl ::serde::Serialize for $name {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $name {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let s = <String as ::serde::Deserialize>::deserialize(d)?;
                s.parse().map_err(::serde::de::Error::custom)
            }
        }

    };
}

/// Reads a nested options object over `base` instead of over its type's `Default`: the fields
/// given replace `base`'s, the rest keep `base`'s values, with the type's own checks of names and
/// types. For a stage whose nested options have defaults of their own (the registration's rigid
/// alignment, the remesh's parametrization), used as `#[serde(deserialize_with = ...)]`.
pub(crate) fn over_base<'de, D, T>(d: D, base: T, what: &str) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::Serialize + serde::de::DeserializeOwned,
{
    use serde::de::Error;
    use serde::Deserialize;
    use serde_json::{Map, Value};
    let given = Map::<String, Value>::deserialize(d)?;
    let Value::Object(mut fields) = serde_json::to_value(base).map_err(D::Error::custom)? else {
        return Err(D::Error::custom(format!("{what} are not a JSON object")));
    };
    fields.extend(given);
    serde_json::from_value(Value::Object(fields)).map_err(D::Error::custom)
}

#[cfg(test)]
mod tests {

    crate::named_enum! {
        /// A test enum.
        pub(crate) enum Colour: "colour", default DarkBlue {
            /// Red.
            Red = "red",
            /// Dark blue.
            DarkBlue = "dark_blue",
        }
    }

    #[test]
    fn names_round_trip_through_every_form() {
        for &c in Colour::ALL {
            assert_eq!(c.to_string().parse::<Colour>().unwrap(), c);
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(json, format!("\"{}\"", c.name()));
            assert_eq!(serde_json::from_str::<Colour>(&json).unwrap(), c);
        }
        assert_eq!(Colour::default(), Colour::DarkBlue);
        let e = "green".parse::<Colour>().unwrap_err();
        assert_eq!(e.option, "colour");
        assert_eq!(
            e.to_string(),
            "option colour = \"green\": expected one of red, dark_blue"
        );
    }
}
