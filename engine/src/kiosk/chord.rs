//! Key chords: the only way out of the kiosk from a keyboard
//! (`ctrl+alt+q` by default) and the key that saves the editing state.
//! A chord is modifiers plus one key, written `ctrl+shift+f12`; keys are
//! the window system's logical key names, lower-cased, so this module
//! knows nothing of winit.

/// Modifier keys held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Modifiers {
    pub ctrl: bool,
    pub alt: bool,
    pub shift: bool,
    pub logo: bool,
}

/// Modifiers plus one key.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Chord {
    pub modifiers: Modifiers,
    /// Lower-case key name: "q", "f12", "escape", "space".
    pub key: String,
}

impl Chord {
    /// Parses `ctrl+alt+q`; the error says what was expected.
    pub fn parse(text: &str) -> Result<Chord, String> {
        let mut m = Modifiers::default();
        let mut key: Option<String> = None;
        for part in text.split('+').map(|p| p.trim().to_lowercase()) {
            match part.as_str() {
                "ctrl" | "control" => m.ctrl = true,
                "alt" => m.alt = true,
                "shift" => m.shift = true,
                "super" | "logo" | "meta" => m.logo = true,
                "" => return Err(format!("{text:?}: expected MODIFIER+...+KEY, found an empty part")),
                k => {
                    if let Some(prev) = &key {
                        return Err(format!("{text:?}: expected one key, found {prev:?} and {k:?}"));
                    }
                    key = Some(k.to_string());
                }
            }
        }
        let key = key.ok_or_else(|| format!("{text:?}: expected a key after the modifiers (e.g. ctrl+alt+q)"))?;
        if m == Modifiers::default() && key.chars().count() == 1 {
            // A bare letter would let anyone brushing the keyboard end the display.
            return Err(format!("{text:?}: a single character needs at least one modifier (e.g. ctrl+alt+{key})"));
        }
        Ok(Chord { modifiers: m, key })
    }

    /// Whether a key press with these modifiers completes the chord.
    pub fn matches(&self, key: &str, modifiers: Modifiers) -> bool {
        modifiers == self.modifiers && key.eq_ignore_ascii_case(&self.key)
    }
}

impl std::fmt::Display for Chord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = self.modifiers;
        for (on, name) in [(m.ctrl, "ctrl"), (m.alt, "alt"), (m.shift, "shift"), (m.logo, "super")] {
            if on {
                write!(f, "{name}+")?;
            }
        }
        write!(f, "{}", self.key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_matches_exactly() {
        let c = Chord::parse("Ctrl+Alt+Q").unwrap();
        assert_eq!(c.to_string(), "ctrl+alt+q");
        let ca = Modifiers { ctrl: true, alt: true, ..Default::default() };
        assert!(c.matches("q", ca));
        assert!(c.matches("Q", ca));
        assert!(!c.matches("q", Modifiers { ctrl: true, ..Default::default() }), "alt missing");
        assert!(!c.matches("q", Modifiers { shift: true, ..ca }), "an extra modifier is another chord");
        assert!(!c.matches("w", ca));
        assert!(Chord::parse("f12").is_ok(), "a named key alone is fine");
    }

    #[test]
    fn bad_chords_say_what_was_expected() {
        assert!(Chord::parse("ctrl+").unwrap_err().contains("empty part"));
        assert!(Chord::parse("ctrl+alt").unwrap_err().contains("expected a key"));
        assert!(Chord::parse("ctrl+a+b").unwrap_err().contains("one key"));
        assert!(Chord::parse("q").unwrap_err().contains("modifier"));
    }
}
