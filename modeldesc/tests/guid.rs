//! The GUID is a function of the written interface: stable across builds, different after
//! any interface change, blind to the generation date.

mod common;

use modeldesc::{VariableDecl, content_guid};

fn guid_of(declaration: &modeldesc::ModelDeclaration) -> String {
    declaration.build().unwrap().guid
}

#[test]
fn has_the_braced_8_4_4_4_12_form() {
    let guid = guid_of(&common::rr_plant());
    let inner = guid
        .strip_prefix('{')
        .and_then(|rest| rest.strip_suffix('}'))
        .expect("braces");
    let groups: Vec<_> = inner.split('-').map(str::len).collect();
    assert_eq!(groups, [8, 4, 4, 4, 12]);
    assert!(
        inner
            .chars()
            .all(|c| c == '-' || c.is_ascii_digit() || ('a'..='f').contains(&c))
    );
    // RFC 9562 version 8, variant 10xx.
    assert_eq!(&inner[14..15], "8");
    assert!("89ab".contains(&inner[19..20]));
}

#[test]
fn is_stable_across_builds() {
    assert_eq!(guid_of(&common::rr_plant()), guid_of(&common::rr_plant()));
    assert_eq!(guid_of(&common::rr_fbl()), guid_of(&common::rr_fbl()));
    let first = common::rr_plant().build().unwrap().to_xml().unwrap();
    let second = common::rr_plant().build().unwrap().to_xml().unwrap();
    assert_eq!(first, second, "byte-identical XML");
}

#[test]
fn differs_between_fmus() {
    assert_ne!(guid_of(&common::rr_plant()), guid_of(&common::rr_fbl()));
}

#[test]
fn changes_when_a_variable_is_added() {
    let before = guid_of(&common::rr_plant());
    let after = guid_of(&common::rr_plant().variable(VariableDecl::output("qdd[1]")));
    assert_ne!(before, after);
}

#[test]
fn changes_with_any_interface_detail() {
    let base = guid_of(&common::rr_plant());

    let mut flag = common::rr_plant();
    flag.co_simulation.can_get_and_set_fmu_state = true;
    assert_ne!(base, guid_of(&flag), "capability flag");

    let mut start = common::rr_plant();
    start.variables[6] = start.variables[6].clone().start(0.5);
    assert_ne!(base, guid_of(&start), "start value of q0[1]");

    let mut reference = common::rr_plant();
    reference.variables[0].value_reference = Some(100);
    assert_ne!(base, guid_of(&reference), "value reference");
}

#[test]
fn ignores_the_generation_date() {
    let base = common::rr_plant();
    let mut later = common::rr_plant();
    later.generation_date_and_time = Some("2031-05-06T07:08:09Z".to_owned());
    let (base, later) = (base.build().unwrap(), later.build().unwrap());
    assert_ne!(base.generation_date_and_time, later.generation_date_and_time);
    assert_eq!(base.guid, later.guid);
}

#[test]
fn written_guid_is_the_content_guid_of_the_written_file() {
    let xml = common::rr_fbl().build().unwrap().to_xml().unwrap();
    let parsed = modeldesc::from_xml(&xml).unwrap();
    assert_eq!(parsed.guid, content_guid(&parsed).unwrap());
}
