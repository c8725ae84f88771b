//! Words for bash: what bumpyield writes into a script or prints for a user to paste.

use anyhow::{bail, Result};
use std::fmt::Write;

/// `word` as one bash word, to paste or to write into a script: shlex's quoting, with each
/// control character as bash's `$'\xHH'` (a terminal acts on a raw one when it is pasted).
pub fn quote(word: &str) -> String {
    if word.is_empty() {
        return "''".into();
    }
    let mut out = String::new();
    let mut rest = word;
    while let Some(c) = rest.chars().next() {
        if c.is_control() {
            let mut bytes = [0; 4];
            out.push_str("$'");
            for b in c.encode_utf8(&mut bytes).bytes() {
                let _ = write!(out, "\\x{b:02x}");
            }
            out.push('\'');
            rest = &rest[c.len_utf8()..];
        } else {
            let plain = rest.find(char::is_control).unwrap_or(rest.len());
            // No control character, so no NUL: shlex quotes it.
            out.push_str(&shlex::try_quote(&rest[..plain]).unwrap_or_default());
            rest = &rest[plain..];
        }
    }
    out
}

/// `words` as a bash command line, each word quoted.
pub fn command_line<'a>(words: impl IntoIterator<Item = &'a str>) -> String {
    words.into_iter().map(quote).collect::<Vec<_>>().join(" ")
}

/// Refuses a value holding a control character (a line break above all), which would end its
/// line of a script, comments included, and start a line of its own; `what` names the value.
pub fn one_line(what: &str, value: &str) -> Result<()> {
    if value.chars().any(char::is_control) {
        bail!(
            "{what} {value:?}: a control character (a line break, a tab) cannot go into a script"
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What bash makes of `line`: its words.
    fn bash_words(line: &str) -> Vec<String> {
        let out = std::process::Command::new("bash")
            .args(["-c", &format!("printf '%s\\0' {line}")])
            .output()
            .expect("bash");
        assert!(out.status.success(), "{line}");
        let mut words: Vec<String> = String::from_utf8(out.stdout)
            .expect("UTF-8")
            .split('\0')
            .map(String::from)
            .collect();
        words.pop();
        words
    }

    #[test]
    fn every_word_comes_back_whole_from_bash() {
        let words = [
            "plain/path.toml",
            "",
            "a b",
            "it's",
            "$(id)",
            "`id`",
            "\"q\" \\ ; & | * ? ~ # ! {a,b} %",
            "line\nbreak",
            "tab\there\r\u{1b}[31m",
            "\u{85}é",
        ];
        assert_eq!(bash_words(&command_line(words)), words);
        assert_eq!(quote("plain/path.toml"), "plain/path.toml");
        assert!(!quote("a\u{1b}b\nc").chars().any(char::is_control));
    }

    #[test]
    fn a_control_character_is_named_and_refused() {
        let err = one_line("SCENARIO", "a\n#SBATCH")
            .expect_err("refused")
            .to_string();
        assert!(err.contains("SCENARIO \"a\\n#SBATCH\""), "{err}");
        assert!(one_line("SCENARIO", "a b$(id)'").is_ok());
    }
}
