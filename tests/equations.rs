//! The equations listing's parser and operation counter (`arcgen::equations`), on small listings.

use arcgen::equations::{Listing, Ops, count_ops};

#[test]
fn counts_operators() {
    let o = count_ops("let x = -a * (b - c) + -0.5 * q1.sin() - d;");
    assert_eq!(o, Ops { mul: 2, add: 3, neg: 2, trig: 1 });
}

#[test]
fn closure_reaches_inputs() {
    let text = "### v_1\n\nsum\n\n```rust\nlet v1_2 = qd1 * 2.0;\n```\n### tau_1\n\nt\n\n```rust\nlet tau1 = v1_2\n    - kd1 * s1;\n```\n";
    let l = Listing::parse(text);
    let roots = l.find("tau_1").unwrap();
    let (stmts, inputs) = l.closure(&roots);
    assert_eq!(stmts.len(), 2);
    assert_eq!(inputs.into_iter().collect::<Vec<_>>(), ["kd1", "qd1", "s1"]);
    assert_eq!(l.statement(stmts[1]), "let tau1 = v1_2 - kd1 * s1;");
}
