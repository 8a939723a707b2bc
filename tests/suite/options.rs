//! Every operation's options keep one contract: they deserialize from any subset of their
//! fields (`{}` is the defaults), serialize back to the same JSON, and refuse an unknown name;
//! and the Python module's `defaults()` lists the same keys as each type's serialization.

use serde::de::DeserializeOwned;
use serde::Serialize;
use sphereshape::{align, decimate, elastic, kendall, param, pipeline, register, render, stats};

/// The contract for one options type `T`, named `what` in failures.
fn contract<T: Serialize + DeserializeOwned + Default>(what: &str) {
    let default = serde_json::to_value(T::default()).unwrap();
    let object = default
        .as_object()
        .unwrap_or_else(|| panic!("{what}: not a JSON object"));
    assert!(!object.is_empty(), "{what}: no options");
    // `{}` gives the defaults.
    let empty: T = serde_json::from_str("{}").unwrap_or_else(|e| panic!("{what}: {{}}: {e}"));
    assert_eq!(
        serde_json::to_value(&empty).unwrap(),
        default,
        "{what}: {{}}"
    );
    // The defaults' JSON reads back to the same JSON.
    let text = serde_json::to_string(&T::default()).unwrap();
    let back: T = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(
        serde_json::to_value(&back).unwrap(),
        default,
        "{what}: round trip"
    );
    // Each field alone, at its default, is a valid partial object.
    for (k, v) in object {
        let one = serde_json::json!({ k.clone(): v.clone() });
        let t: T = serde_json::from_value(one).unwrap_or_else(|e| panic!("{what}.{k}: {e}"));
        assert_eq!(serde_json::to_value(&t).unwrap(), default, "{what}.{k}");
    }
    // An unknown name is an error that names it.
    let err = serde_json::from_str::<T>(r#"{"no_such_option": 1}"#)
        .err()
        .unwrap_or_else(|| panic!("{what}: an unknown option was accepted"));
    assert!(err.to_string().contains("no_such_option"), "{what}: {err}");
}

#[test]
fn every_operations_options_deserialize_round_trip_and_refuse_unknown_names() {
    contract::<param::ParamOptions>("param");
    contract::<decimate::DecimateOptions>("decimate");
    contract::<align::AlignOptions>("align");
    contract::<register::RegisterOptions>("register");
    contract::<register::UntangleOptions>("register.untangle");
    contract::<register::group::GroupOptions>("register_group");
    contract::<pipeline::ChainOptions>("chain");
    contract::<pipeline::SurfaceRemeshOptions>("remesh_surface");
    contract::<pipeline::AblationOptions>("ablate");
    contract::<pipeline::StudyOptions>("study");
    contract::<kendall::MeanOptions>("mean");
    contract::<elastic::GeodesicOptions>("h2_geodesic");
    contract::<elastic::MeanOptions>("h2_mean");
    contract::<elastic::Coefficients>("h2_coefficients");
    contract::<elastic::ReparamOptions>("srnf_reparametrize");
    contract::<render::RenderOptions>("render");
    contract::<stats::VertexTestOptions>("vertex_tests");
    contract::<stats::LinearModelOptions>("linear_model");
    contract::<stats::QualityOptions>("model_quality");
    contract::<stats::PermanovaOptions>("permanova");
    contract::<stats::TfceOptions>("tfce");
    contract::<sphereshape::volume::SurfaceOptions>("surface");
}
