//! `rail_model!("models/x.rail")`: the proc-macro entry point of rail-codegen.
//!
//! ```ignore
//! mod wheelset {
//!     rail_macros::rail_model!("models/wheelset_suspended.rail");
//! }
//! ```
//!
//! The path is relative to the invoking crate's `CARGO_MANIFEST_DIR`. The expansion is the
//! module [`rail_codegen::generate`] returns — the same tokens build.rs formats into
//! `$OUT_DIR/<model>.rs` — followed by one `const _: &str = include_str!("<abs path>");` per
//! file read (the model, its includes, its CSV tables), so cargo recompiles when any of them
//! changes. A rejected model expands to `compile_error!` at the string literal, with the
//! rendered diagnostics (`--> path:line:col`, the line, a caret) as its message.
//!
//! Only the entry point lives here; loading and generation are
//! [`rail_codegen::builder::macro_expansion`], which the tests call directly.

use proc_macro::TokenStream;
use quote::{quote, quote_spanned};
use syn::{LitStr, parse_macro_input};

/// Expands to the generated Rust module items of the `.rail` file at the given path (relative
/// to `CARGO_MANIFEST_DIR`).
#[proc_macro]
pub fn rail_model(input: TokenStream) -> TokenStream {
    let literal = parse_macro_input!(input as LitStr);
    let Some(manifest_dir) = std::env::var_os("CARGO_MANIFEST_DIR") else {
        return error_at(&literal, "rail_model!: CARGO_MANIFEST_DIR is not set (is this built by cargo?)").into();
    };
    match rail_codegen::builder::macro_expansion(&literal.value(), std::path::Path::new(&manifest_dir)) {
        Ok(expansion) => {
            let module = expansion.module;
            let tracked = expansion.tracked.iter().map(|p| p.display().to_string());
            quote! {
                #module
                #( const _: &str = include_str!(#tracked); )*
            }
            .into()
        }
        Err(rendered) => error_at(&literal, &rendered).into(),
    }
}

fn error_at(literal: &LitStr, message: &str) -> proc_macro2::TokenStream {
    // rustc prints `error: ` before the message of compile_error! itself.
    let message = message.strip_prefix("error: ").unwrap_or(message);
    quote_spanned! {literal.span()=> compile_error!(#message);}
}
