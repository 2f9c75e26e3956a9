"""The LLM teacher's ROS-free core: prompt, answer checks, backends, costs, cache, planner.

Importing this package needs neither ``google-genai`` nor ``openai``; a backend imports its SDK
when it is built."""
from .backends import BackendError, Completion, LLMBackend, RetryPolicy, make_backend
from .cache import CachedBackend, ResponseCache
from .costs import DEFAULT_PRICES, CostMeter, PriceTable
from .llm_planner import LLMPlanner, TeacherTrace, correction_resolver, correction_text
from .parse import AnswerError, extract_json, parse_answer
from .prompt import SECTION_TITLES, Prompt, answer_schema, build_prompt

__all__ = ["AnswerError", "BackendError", "CachedBackend", "Completion", "CostMeter",
           "DEFAULT_PRICES", "LLMBackend", "LLMPlanner", "PriceTable", "Prompt",
           "ResponseCache", "RetryPolicy", "SECTION_TITLES", "TeacherTrace", "answer_schema",
           "build_prompt", "correction_resolver", "correction_text", "extract_json",
           "make_backend", "parse_answer"]
