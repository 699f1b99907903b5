//! The words the report uses for each controller ([`ControllerKind::description`]) agree with
//! the controller they describe.

use prnn_cosim::baselines::ControllerKind;

/// Every description is its own, and it names the FMU and its `rls_mode` exactly for the
/// PRNN-ABC variants, with the mode the variant runs.
#[test]
fn each_description_names_its_controller_s_mode() {
    let all = ControllerKind::ALL;
    for (i, a) in all.iter().enumerate() {
        let text = a.description();
        assert!(!text.trim().is_empty(), "{a}: empty description");
        for b in &all[i + 1..] {
            assert_ne!(text, b.description(), "{a} and {b} share a description");
        }
        match a.rls_mode() {
            Some(mode) => {
                assert!(text.contains("the FMU"), "{a}: {text}");
                assert!(
                    text.contains(&format!("rls_mode = {mode}")),
                    "{a} runs rls_mode {mode}: {text}"
                );
                for other in (0..=5).filter(|m| *m != mode) {
                    assert!(
                        !text.contains(&format!("rls_mode = {other}")),
                        "{a}: {text}"
                    );
                }
            }
            None => assert!(
                !text.contains("the FMU") && !text.contains("rls_mode"),
                "{a} is a baseline of the master: {text}"
            ),
        }
    }
}
