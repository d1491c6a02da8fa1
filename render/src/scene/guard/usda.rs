//! Text layers: bracket nesting, counted with openusd's own lexer before its
//! recursive-descent parser sees the text.
//!
//! openusd 0.6's usda parser recurses once per `{`, `[` or `(` level
//! (`parse_dictionary` <-> `parse_value`, prims in prims), so 20,000 nested
//! `dictionary a = {` overflow an 8 MiB stack. Tokens come from
//! `openusd::usda::token::Token`, the lexer the parser itself uses, so
//! brackets inside strings, asset paths, path literals and comments are
//! skipped exactly as the parser skips them.

use logos::Logos;
use openusd::usda::token::Token;

/// Check that `text` nests `{ [ (` at most `max` levels deep. The lexer
/// stops at its first error (the parser rejects the text there too).
pub fn check_nesting(text: &str, max: usize) -> Result<(), String> {
    let mut depth = 0usize;
    let mut lex = Token::lexer(text);
    while let Some(t) = lex.next() {
        match t {
            Ok(Token::Punctuation('{' | '[' | '(')) => {
                depth += 1;
                if depth > max {
                    let line = text[..lex.span().start].matches('\n').count() + 1;
                    return Err(format!(
                        "line {line}: brackets nest deeper than {max} levels"
                    ));
                }
            }
            Ok(Token::Punctuation('}' | ']' | ')')) => depth = depth.saturating_sub(1),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(())
}
